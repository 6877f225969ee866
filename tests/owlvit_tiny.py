"""The tiny OWL-ViT checkpoint (kept for tests that import it from here); the tiny
checkpoints of every open-vocabulary backend are in tests/open_vocabulary_tiny.py."""

from tests.open_vocabulary_tiny import write_tiny_owlvit

__all__ = ["write_tiny_owlvit"]
