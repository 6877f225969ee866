"""Reasoning (Sec. III-B to III-D): the photographer's vocabulary, the planners and critics."""
