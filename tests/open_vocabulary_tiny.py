"""Randomly initialised tiny OWL-ViT, OWLv2 and Grounding DINO checkpoints written to a
folder (model, processor and a tokenizer with a made-up vocabulary), to test the
open-vocabulary backends' loading and plumbing without downloading anything. Each is
seeded, so the same weights come out whatever ran before in the process."""

from __future__ import annotations

import json
from collections.abc import Callable
from pathlib import Path

LETTERS = "abcdefghijklmnopqrstuvwxyz"


def _seeded(build: Callable[[], object]) -> object:
    import torch

    with torch.random.fork_rng():  # the same weights whatever ran before in this process
        torch.manual_seed(0)
        return build()


def _clip_tokenizer(folder: Path):
    """A CLIP BPE tokenizer over single letters (every word spelt out letter by letter)."""
    from transformers import CLIPTokenizer

    # Id 0 is padding: OWL models ignore queries that start with it.
    vocab = {"!": 0, "<|startoftext|>": 1, "<|endoftext|>": 2}
    for c in LETTERS:
        vocab[c] = len(vocab)
        vocab[c + "</w>"] = len(vocab)
    (folder / "vocab.json").write_text(json.dumps(vocab))
    (folder / "merges.txt").write_text("#version: 0.2\n")
    return CLIPTokenizer(str(folder / "vocab.json"), str(folder / "merges.txt"),
                         model_max_length=64, pad_token="!")


def _write_owl(folder: Path, family: str) -> Path:
    import torch
    import transformers

    folder.mkdir(parents=True, exist_ok=True)
    tokenizer = _clip_tokenizer(folder)
    prefix = {"owlvit": "OwlViT", "owlv2": "Owlv2"}[family]
    size = {"height": 64, "width": 64}
    image_processor = getattr(transformers, f"{prefix}ImageProcessor")(size=size, crop_size=size)
    processor = getattr(transformers, f"{prefix}Processor")(image_processor=image_processor,
                                                             tokenizer=tokenizer)
    small = dict(hidden_size=32, intermediate_size=37, num_hidden_layers=2,
                 num_attention_heads=4)
    config = getattr(transformers, f"{prefix}Config")(
        text_config=dict(vocab_size=tokenizer.vocab_size, max_position_embeddings=64,
                         pad_token_id=0, bos_token_id=1, eos_token_id=2, **small),
        vision_config=dict(image_size=64, patch_size=16, **small), projection_dim=32)
    model = _seeded(lambda: getattr(transformers, f"{prefix}ForObjectDetection")(config))
    # Random box-head weights give boxes a fraction of a pixel wide; with the last layer at
    # zero each patch predicts its own box (the head's prior), so boxes are sane.
    with torch.no_grad():
        model.box_head.dense2.weight.zero_()
        model.box_head.dense2.bias.zero_()
    model_dir = folder / "model"
    model.save_pretrained(model_dir)
    processor.save_pretrained(model_dir)
    return model_dir


def write_tiny_owlvit(folder: Path) -> Path:
    """A tiny OWL-ViT checkpoint directory under folder (64x64 input, 4x4 patches)."""
    return _write_owl(folder, "owlvit")


def write_tiny_owlv2(folder: Path) -> Path:
    """A tiny OWLv2 checkpoint directory under folder (input padded to 64x64, 4x4 patches)."""
    return _write_owl(folder, "owlv2")


def write_tiny_grounding_dino(folder: Path) -> Path:
    """A tiny Grounding DINO checkpoint directory under folder: a 4-stage Swin backbone, a
    one-layer BERT, one encoder and two decoder layers (the fewest that tie the box heads),
    20 box queries, input resized to a 64-pixel short side."""
    from transformers import (
        BertTokenizer,
        GroundingDinoConfig,
        GroundingDinoForObjectDetection,
        GroundingDinoImageProcessor,
        GroundingDinoProcessor,
    )

    folder.mkdir(parents=True, exist_ok=True)
    # The model splits the prompt into phrases at BERT's ids for [CLS], [SEP], "." and "?"
    # (101, 102, 1012, 1029), so the made-up vocabulary keeps those ids.
    fixed = {0: "[PAD]", 100: "[UNK]", 101: "[CLS]", 102: "[SEP]", 103: "[MASK]",
             1012: ".", 1029: "?"}
    tokens = [fixed.get(i, f"[unused{i}]") for i in range(1030)]
    tokens += [t for c in LETTERS for t in (c, "##" + c)]
    tokenizer = BertTokenizer(vocab={t: i for i, t in enumerate(tokens)}, do_lower_case=True)
    image_processor = GroundingDinoImageProcessor(size={"shortest_edge": 64,
                                                        "longest_edge": 96})
    processor = GroundingDinoProcessor(image_processor=image_processor, tokenizer=tokenizer)
    config = GroundingDinoConfig(
        backbone_config=dict(model_type="swin", embed_dim=8, depths=[1, 1, 1, 1],
                             num_heads=[1, 1, 1, 1], window_size=4, image_size=64,
                             out_indices=[2, 3, 4]),
        text_config=dict(model_type="bert", vocab_size=len(tokens), hidden_size=32,
                         num_hidden_layers=1, num_attention_heads=2, intermediate_size=32,
                         max_position_embeddings=64),
        d_model=32, encoder_layers=1, decoder_layers=2, encoder_ffn_dim=32,
        decoder_ffn_dim=32, encoder_attention_heads=2, decoder_attention_heads=2,
        encoder_n_points=2, decoder_n_points=2, num_queries=20, max_text_len=64)
    model_dir = folder / "model"
    _seeded(lambda: GroundingDinoForObjectDetection(config)).save_pretrained(model_dir)
    processor.save_pretrained(model_dir)
    return model_dir


TINY = {"owlvit": write_tiny_owlvit, "owlv2": write_tiny_owlv2,
        "grounding_dino": write_tiny_grounding_dino}
