"""Match: turn a stream of query descriptors into route positions or "off route"."""

from intoer_app.match.base import Matcher
from intoer_app.match.factory import make_matcher
from intoer_app.match.params import FlowParams
from intoer_app.match.result import MatchResult

__all__ = ["FlowParams", "MatchResult", "Matcher", "make_matcher"]
