"""intoer_app: a wearable visual route-following aid for blind and low-vision pedestrians.

Pipeline stages live in one sub-package each and talk through plain data:
capture (Frame) -> embed (uint8 code) -> route store (Route) -> match (MatchResult)
-> nav (cue policy: Cue) -> speak (audio engine).
"""

__version__ = "0.1.0"
