"""Background work and the controller that starts it: engine adapters, analyses, export, re-tracking, playback, the session."""
