"""PhotoAgent: a robotic photographer with spatial and aesthetic understanding."""

__version__ = "0.1.0"
