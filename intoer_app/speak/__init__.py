"""Speak: cues, earcons, text to speech and the single audio arbiter."""
