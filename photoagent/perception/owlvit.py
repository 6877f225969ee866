"""The open-vocabulary detector backend: OWL-ViT through transformers, with weights from
a local directory (`detect.owlvit.model`; nothing is downloaded at run time). Fetch them
once on a machine with internet: `huggingface-cli download google/owlvit-base-patch32
--local-dir models/owlvit`."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from photoagent.errors import InputError
from photoagent.perception.detect import Observation


class OwlViT:
    def __init__(self, model_dir: Path, threshold: float) -> None:
        try:
            from transformers import OwlViTForObjectDetection, OwlViTProcessor
        except ImportError:
            raise InputError("detect.owlvit.model is set but transformers is not installed: "
                             "pip install -e '.[owlvit]'") from None
        if not (model_dir / "config.json").exists():
            raise InputError(f"detect.owlvit.model: {model_dir} holds no config.json "
                             "(expected a local OWL-ViT checkpoint directory)")
        self.processor = OwlViTProcessor.from_pretrained(model_dir, local_files_only=True)
        self.model = OwlViTForObjectDetection.from_pretrained(model_dir, local_files_only=True)
        self.model.eval()
        self.threshold = threshold

    def observe(self, rgb: np.ndarray, queries: list[str], view: int) -> list[Observation]:
        """Boxes in one RGB view [H, W, 3] for each text query, above the threshold."""
        import torch

        inputs = self.processor(text=[[f"a photo of a {q}" for q in queries]], images=rgb,
                                return_tensors="pt", padding=True, truncation=True)
        with torch.no_grad():
            outputs = self.model(**inputs)
        size = torch.tensor([rgb.shape[:2]])
        result = self.processor.post_process_grounded_object_detection(
            outputs, threshold=self.threshold, target_sizes=size)[0]
        return [Observation(view=view, label=queries[int(label)], score=float(score),
                            box_px=tuple(float(v) for v in box))
                for box, score, label in zip(result["boxes"], result["scores"],
                                             result["labels"], strict=True)]
