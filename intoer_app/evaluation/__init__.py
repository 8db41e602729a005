"""Evaluation: the field's metrics and the accuracy studies."""
