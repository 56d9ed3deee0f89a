"""TSSW Studio, the PySide6 editor over the ``tssw`` engine."""
