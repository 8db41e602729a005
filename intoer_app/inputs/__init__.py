"""One-button input: pure press-pattern decoding (``buttons``) and the sources that
deliver presses from a keyboard, a GPIO pin or a serial button (``sources``)."""

from intoer_app.inputs.buttons import (ButtonEvent, LandmarkMarker, PressDecoder,
                                       decode_presses, nav_action)
from intoer_app.inputs.sources import (ButtonSource, GpioButton, KeyboardButtons,
                                       SerialButton, open_buttons)

__all__ = ["ButtonEvent", "ButtonSource", "GpioButton", "KeyboardButtons", "LandmarkMarker",
           "PressDecoder", "SerialButton", "decode_presses", "nav_action", "open_buttons"]
