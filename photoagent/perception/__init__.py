"""Perception (Sec. III-B): objects in the captured views, lifted to 3D world boxes."""
