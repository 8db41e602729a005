"""Navigation: the cue policy (pure) and the loop that joins capture, embed, match, speak."""
