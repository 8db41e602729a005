"""``intoer model info|build`` through the real argparse wiring."""

import argparse
import importlib.util
import shutil
import subprocess
import sys

import pytest

from intoer_app.commands import model as model_cmd
from intoer_app.embed.embedder import PACKAGE_MODEL_DIR, Embedder
from intoer_app.errors import ModelError


def parse(argv):
    parser = argparse.ArgumentParser(prog="intoer")
    model_cmd.register(parser.add_subparsers(dest="command", required=True))
    return parser.parse_args(argv)


def test_model_info_prints_verified_summary(capsys):
    args = parse(["model", "info", "--model-dir", str(PACKAGE_MODEL_DIR)])
    assert args.func(args) == 0
    out = capsys.readouterr().out
    e = Embedder()
    assert e.manifest_sha256 in out
    assert e.manifest["onnx"]["sha256"] in out and "8192 selected values" in out


def test_model_info_refuses_tampered_copy(tmp_path):
    bad = tmp_path / "m"
    shutil.copytree(PACKAGE_MODEL_DIR, bad)
    (bad / "code_params.npy").write_bytes(b"not numpy")
    args = parse(["model", "info", "--model-dir", str(bad)])
    with pytest.raises(ModelError, match="code_params.npy"):
        args.func(args)


def test_build_arguments_parse():
    args = parse(["model", "build", "--blocks", "4,7", "--calib", "a", "--calib", "b", "--input-size", "160x224"])
    assert args.blocks == (4, 7) and [str(p) for p in args.calib] == ["a", "b"] and args.input_size == (160, 224)
    with pytest.raises(SystemExit):
        parse(["model", "build", "--blocks", "x"])


@pytest.mark.skipif(importlib.util.find_spec("torch") is not None, reason="torch installed: the hint path is not reachable")
def test_build_without_torch_gives_install_hint():
    args = parse(["model", "build", "--out", "unused"])
    with pytest.raises(ModelError, match=r"pip install '\.\[build\]'"):
        args.func(args)


def test_runtime_embedder_never_imports_torch():
    code = "import sys, intoer_app.embed.embedder, intoer_app.commands.model; sys.exit('torch' in sys.modules)"
    assert subprocess.run([sys.executable, "-c", code]).returncode == 0
