"""Embed: the int8 ONNX ConvNet slice and the 8-bit descriptor code."""
