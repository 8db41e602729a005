"""Match: turn a stream of query descriptors into route positions or "off route"."""

from intoer_app.match.result import MatchResult

__all__ = ["MatchResult"]
