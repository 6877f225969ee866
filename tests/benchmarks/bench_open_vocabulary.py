"""What the open-vocabulary backends cost on this CPU: each at its public checkpoint's full
size (google/owlvit-base-patch32, google/owlv2-base-patch16-ensemble,
IDEA-Research/grounding-dino-tiny), built from the config with random weights (nothing
is downloaded; the weights do not change the arithmetic), on one 640x480 view asked for
two queries. Prints the parameters, the image processor's time, and the forward pass's
- CPU time on one thread (the main thread's `thread_time`, best of two after a warm-up):
  the work itself, which other processes on a shared machine do not inflate;
- wall time on all of torch's threads (best of three): what a user waits on an idle
  machine, but on a shared one it is as slow as the other processes make it.
README.md quotes these figures.
"""

from __future__ import annotations

import time
from collections.abc import Callable

import numpy as np
import torch
from timing import best_of

QUERIES = 2
RGB = np.random.default_rng(0).integers(0, 256, (480, 640, 3), dtype=np.uint8)


def owl(family: str):
    import transformers

    prefix = {"owlvit": "OwlViT", "owlv2": "Owlv2"}[family]
    # owlvit-base-patch32 is the config's default; owlv2-base-patch16-ensemble sees 960x960.
    vision = {} if family == "owlvit" else {"image_size": 960, "patch_size": 16}
    config = getattr(transformers, f"{prefix}Config")(vision_config=vision)
    model = getattr(transformers, f"{prefix}ForObjectDetection")(config).eval()
    processor = getattr(transformers, f"{prefix}ImageProcessor")(
        **({} if family == "owlvit" else {"size": {"height": 960, "width": 960}}))
    # 16 tokens a query; the highest id is the end-of-text token the text tower pools.
    ids = torch.randint(1000, 2000, (QUERIES, 16))
    ids[:, 0], ids[:, -1] = config.text_config.bos_token_id, config.text_config.vocab_size - 1
    text = {"input_ids": ids, "attention_mask": torch.ones_like(ids)}
    return model, lambda: processor(RGB, return_tensors="pt"), text


def grounding_dino():
    from transformers import (
        GroundingDinoConfig,
        GroundingDinoForObjectDetection,
        GroundingDinoImageProcessor,
    )

    model = GroundingDinoForObjectDetection(GroundingDinoConfig()).eval()  # Swin-T + BERT-base
    processor = GroundingDinoImageProcessor()  # short side 800 (640x480 -> 1066x800)
    # [CLS] a b . c d . [SEP]: two two-token phrases.
    ids = torch.tensor([[101, 2000, 2001, 1012, 2002, 2003, 1012, 102]])
    text = {"input_ids": ids, "attention_mask": torch.ones_like(ids),
            "token_type_ids": torch.zeros_like(ids)}
    return model, lambda: processor(RGB, return_tensors="pt"), text


def main() -> None:
    torch.manual_seed(0)
    print(f"one 640x480 view, {QUERIES} queries, torch {torch.__version__}, "
          f"{torch.get_num_threads()} threads")
    for name, build in (("owlvit", lambda: owl("owlvit")), ("owlv2", lambda: owl("owlv2")),
                        ("grounding_dino", grounding_dino)):
        model, preprocess, text = build()
        params = sum(p.numel() for p in model.parameters()) / 1e6
        pixels = preprocess()
        shape = "x".join(str(s) for s in pixels["pixel_values"].shape[-2:])

        def forward(model=model, pixels=pixels, text=text):
            with torch.inference_mode():
                model(**pixels, **text)

        pre = best_of(preprocess, repeat=3)
        threads = torch.get_num_threads()
        torch.set_num_threads(1)
        forward()  # warm-up
        cpu = min(thread_time(forward) for _ in range(2))
        torch.set_num_threads(threads)
        wall = best_of(forward, repeat=3, warmup=True)
        print(f"{name:15s} {params:6.1f} M parameters, input {shape}: preprocess "
              f"{pre:4.2f} s, forward {cpu:5.2f} s CPU on 1 thread, {wall:5.2f} s wall "
              f"on {threads}")
        del model


def thread_time(fn: Callable[[], object]) -> float:
    """CPU seconds the calling thread spends in fn (with torch on one thread: all of it)."""
    t0 = time.thread_time()
    fn()
    return time.thread_time() - t0


if __name__ == "__main__":
    main()
