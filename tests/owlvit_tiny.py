"""A randomly initialised tiny OWL-ViT checkpoint written to a folder, to test the
backend's loading and plumbing without downloading weights."""

from __future__ import annotations

import json
from pathlib import Path


def write_tiny_owlvit(folder: Path) -> Path:
    from transformers import (
        CLIPTokenizer,
        OwlViTConfig,
        OwlViTForObjectDetection,
        OwlViTImageProcessor,
        OwlViTProcessor,
    )

    folder.mkdir(parents=True, exist_ok=True)
    # Id 0 is padding: OWL-ViT ignores queries that start with it.
    vocab = {"!": 0, "<|startoftext|>": 1, "<|endoftext|>": 2}
    for c in "abcdefghijklmnopqrstuvwxyz":
        vocab[c] = len(vocab)
        vocab[c + "</w>"] = len(vocab)
    (folder / "vocab.json").write_text(json.dumps(vocab))
    (folder / "merges.txt").write_text("#version: 0.2\n")
    tokenizer = CLIPTokenizer(str(folder / "vocab.json"), str(folder / "merges.txt"),
                              model_max_length=64, pad_token="!")
    size = {"height": 64, "width": 64}
    processor = OwlViTProcessor(image_processor=OwlViTImageProcessor(size=size, crop_size=size),
                                tokenizer=tokenizer)
    small = dict(hidden_size=32, intermediate_size=37, num_hidden_layers=2,
                 num_attention_heads=4)
    config = OwlViTConfig(
        text_config=dict(vocab_size=len(vocab), max_position_embeddings=64, pad_token_id=0,
                         bos_token_id=1, eos_token_id=2, **small),
        vision_config=dict(image_size=64, patch_size=16, **small), projection_dim=32)
    model_dir = folder / "model"
    import torch

    with torch.random.fork_rng():  # the same weights whatever ran before in this process
        torch.manual_seed(0)
        OwlViTForObjectDetection(config).save_pretrained(model_dir)
    processor.save_pretrained(model_dir)
    return model_dir
