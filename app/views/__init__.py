"""Viewer widgets: frame viewer, overlays, timeline, curves, 3D surfaces."""
