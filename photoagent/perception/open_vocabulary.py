"""Open-vocabulary detector backends: OWL-ViT, OWLv2 and Grounding DINO through
transformers (`pip install -e '.[owlvit]'`), behind one interface.

Each backend turns one RGB view and the text queries into 2D `Observation`s (box_px in
the view's pixels, x0, y0, x1, y1 with (0, 0) the top-left corner; label one of the
queries; score in [0, 1]); `detect.from_boxes` lifts them to 3D. A backend is named by
`detect.<backend>.model`: a local checkpoint directory (loaded with nothing downloaded),
or a Hugging Face model id such as google/owlv2-base-patch16-ensemble, which
transformers downloads and caches on first use for a user with a network.
"""

from __future__ import annotations

import re
from abc import ABC, abstractmethod
from pathlib import Path
from typing import Any, ClassVar

import numpy as np

from photoagent.errors import InputError
from photoagent.perception.detect import Observation

# The public checkpoint each backend is meant for (README.md, Perception: detect).
MODEL_IDS = {"owlvit": "google/owlvit-base-patch32",
             "owlv2": "google/owlv2-base-patch16-ensemble",
             "grounding_dino": "IDEA-Research/grounding-dino-tiny"}

# owner/name, as the hub spells a model id.
_HUB_ID = re.compile(r"[A-Za-z0-9][\w.-]*/[A-Za-z0-9][\w.-]*")


def model_source(model: str, key: str) -> tuple[str | Path, bool]:
    """Where a checkpoint loads from: (a local directory, True), or (a Hugging Face model id,
    False) when `model` is no directory here and reads as owner/name. A path that is
    neither (absolute, starting with . or ~, or deeper) is an error naming `key`."""
    path = Path(model).expanduser()
    if path.is_dir():
        if not (path / "config.json").is_file():
            raise InputError(f"{key}: {path} holds no config.json (expected a checkpoint "
                             "directory, as save_pretrained or huggingface-cli download write)")
        return path, True
    if _HUB_ID.fullmatch(model):
        return model, False
    raise InputError(f"{key}: {path} holds no config.json (no such directory, and not a "
                     "Hugging Face model id of the form owner/name)")


class OpenVocabularyDetector(ABC):
    """A text-queried box detector from transformers; subclasses say which model class and
    how its outputs become boxes."""

    name: ClassVar[str]  # the detect.backend value, and the config section's name
    model_type: ClassVar[str]  # config.json's model_type
    model_class: ClassVar[str]  # the transformers class with the detection head

    def __init__(self, model: str, threshold: float) -> None:
        try:
            import transformers
        except ImportError:
            raise InputError(f"detect.backend {self.name} needs transformers: "
                             "pip install -e '.[owlvit]'") from None
        key = f"detect.{self.name}.model"
        source, local = model_source(model, key)
        try:
            # The config first: a checkpoint of another family would otherwise load with
            # freshly initialised heads and only a warning.
            found = transformers.AutoConfig.from_pretrained(source, local_files_only=local)
            if found.model_type != self.model_type:
                raise InputError(f"{key}: {model} is not a {self.model_type} checkpoint "
                                 f"(its model_type is {found.model_type}): set "
                                 "detect.backend to the backend that runs it")
            self.processor = transformers.AutoProcessor.from_pretrained(
                source, local_files_only=local)
            self.model = getattr(transformers, self.model_class).from_pretrained(
                source, local_files_only=local)
        except (OSError, ValueError) as error:  # no network, an unknown id, missing files
            where = "the local directory" if local else "the Hugging Face hub"
            raise InputError(f"{key}: could not load {model} from {where} "
                             f"({str(error).splitlines()[0]}); expected a local checkpoint "
                             f"directory or a model id such as {MODEL_IDS[self.name]}"
                             ) from None
        self.model.eval()
        self.threshold = threshold

    @classmethod
    def from_config(cls, section: dict[str, Any]) -> OpenVocabularyDetector:
        """The backend from its config section, detect.<name>."""
        return cls(section["model"], section["threshold"])

    def observe(self, rgb: np.ndarray, queries: list[str], view: int) -> list[Observation]:
        """Boxes in one view, rgb [H, W, 3] uint8, for the text queries (each a noun such as
        "teddy bear"), scored above the threshold; `view` is the capture frame."""
        import torch

        queries = list(dict.fromkeys(q.strip() for q in queries if q.strip()))
        if not queries:
            return []
        with torch.inference_mode():
            boxes, scores, labels = self._detect(rgb, queries)
        return to_observations(boxes, scores, labels, queries, view, rgb.shape[:2])

    @abstractmethod
    def _detect(self, rgb: np.ndarray, queries: list[str]
                ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Boxes [N, 4] x0, y0, x1, y1 in the pixels of rgb (not yet clipped), scores [N]
        in [0, 1] above the threshold, labels [N] indices into queries."""


def to_observations(boxes: np.ndarray, scores: np.ndarray, labels: np.ndarray,
                    queries: list[str], view: int, shape: tuple[int, int]
                    ) -> list[Observation]:
    """Observations from boxes [N, 4] (x0, y0, x1, y1 pixels of an image of shape (H, W)),
    scores [N] and labels [N] (query indices). Boxes are clipped to the image, and those
    left under a pixel wide or tall are dropped: they hold no pixel to lift."""
    h, w = shape
    boxes = np.clip(np.asarray(boxes, float).reshape(-1, 4), 0, [w, h, w, h])
    keep = (boxes[:, 2] - boxes[:, 0] >= 1) & (boxes[:, 3] - boxes[:, 1] >= 1)
    return [Observation(view=view, label=queries[int(label)],
                        score=float(np.clip(score, 0, 1)),
                        box_px=(float(b[0]), float(b[1]), float(b[2]), float(b[3])))
            for b, score, label in zip(boxes[keep], np.asarray(scores)[keep],
                                       np.asarray(labels)[keep], strict=True)]


class OwlViT(OpenVocabularyDetector):
    """OWL-ViT (Minderer et al. 2022): one box per image patch, scored against each query."""

    name = "owlvit"
    model_type = "owlvit"
    model_class = "OwlViTForObjectDetection"

    def _detect(self, rgb: np.ndarray, queries: list[str]
                ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        import torch

        # The prompt template of the OWL papers' text queries.
        inputs = self.processor(text=[[f"a photo of a {q}" for q in queries]], images=rgb,
                                return_tensors="pt", padding=True, truncation=True)
        outputs = self.model(**inputs)
        # The processor's post-processing knows how its image processor resized (OWLv2:
        # padded to a square at the bottom and right, then resized), so the boxes come
        # back in rgb's pixels.
        result = self.processor.post_process_grounded_object_detection(
            outputs, threshold=self.threshold, target_sizes=torch.tensor([rgb.shape[:2]]))[0]
        return result["boxes"].numpy(), result["scores"].numpy(), result["labels"].numpy()


class Owlv2(OwlViT):
    """OWLv2 (Minderer et al. 2023): OWL-ViT's architecture with an objectness head,
    self-trained on web image-text pairs; the same queries and outputs."""

    name = "owlv2"
    model_type = "owlv2"
    model_class = "Owlv2ForObjectDetection"


class GroundingDino(OpenVocabularyDetector):
    """Grounding DINO (Liu et al. 2023): a DETR decoder whose box queries score every token
    of one prompt, the queries joined as "teddy bear . cup ." (lowercase, as trained).

    transformers' post-processing names a box by decoding the prompt's tokens above
    text_threshold, which gives fragments ("tedd bear. cup"); here the tokens are mapped
    back to the query whose characters they cover, and a box takes the query of its best
    token: kept when that token's score exceeds threshold, named when it also exceeds
    text_threshold. Queries past the model's max_text_len tokens are never found.
    """

    name = "grounding_dino"
    model_type = "grounding-dino"
    model_class = "GroundingDinoForObjectDetection"

    def __init__(self, model: str, threshold: float, text_threshold: float) -> None:
        super().__init__(model, threshold)
        self.text_threshold = text_threshold

    @classmethod
    def from_config(cls, section: dict[str, Any]) -> GroundingDino:
        return cls(section["model"], section["threshold"], section["text_threshold"])

    def _detect(self, rgb: np.ndarray, queries: list[str]
                ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        prompt, spans = grounding_prompt(queries)
        offsets = self.processor.tokenizer(prompt, return_offsets_mapping=True)["offset_mapping"]
        owner = token_owners(offsets, spans)
        inputs = self.processor(images=rgb, text=prompt, return_tensors="pt")
        outputs = self.model(**inputs)
        n = min(len(owner), outputs.logits.shape[-1])  # logits cover max_text_len tokens
        probs = outputs.logits[0, :, :n].sigmoid().numpy()  # [boxes, tokens]
        per_query = np.zeros((len(probs), len(queries)))
        for j in range(len(queries)):
            mine = owner[:n] == j
            if mine.any():
                per_query[:, j] = probs[:, mine].max(axis=1)
        labels = per_query.argmax(axis=1)
        scores = per_query.max(axis=1)
        keep = (scores > self.threshold) & (scores > self.text_threshold)
        h, w = rgb.shape[:2]
        cx, cy, bw, bh = outputs.pred_boxes[0].numpy()[keep].T  # normalised to the image
        boxes = np.stack([cx - bw / 2, cy - bh / 2, cx + bw / 2, cy + bh / 2], axis=1)
        return boxes * [w, h, w, h], scores[keep], labels[keep]


def grounding_prompt(queries: list[str]) -> tuple[str, list[tuple[int, int]]]:
    """Grounding DINO's prompt, "q0 . q1 .", and each query's character span in it. A full
    stop inside a query would split it into two phrases, so it becomes a space."""
    prompt, spans = "", []
    for query in queries:
        text = " ".join(query.lower().replace(".", " ").split())
        spans.append((len(prompt), len(prompt) + len(text)))
        prompt += text + " . "
    return prompt.rstrip(), spans


def token_owners(offsets: list[tuple[int, int]], spans: list[tuple[int, int]]) -> np.ndarray:
    """For each token, given its character offsets (start, end) in the prompt, the index of
    the query span that holds it; -1 for special tokens ([CLS], [SEP]) and separators."""
    owner = np.full(len(offsets), -1)
    for t, (start, end) in enumerate(offsets):
        if end <= start:
            continue  # special tokens have no characters
        owner[t] = next((j for j, (s, e) in enumerate(spans) if s <= start and end <= e), -1)
    return owner


BACKENDS: dict[str, type[OpenVocabularyDetector]] = {
    cls.name: cls for cls in (OwlViT, Owlv2, GroundingDino)}


def make_detector(backend: str, section: dict[str, Any]) -> OpenVocabularyDetector:
    """The open-vocabulary backend named `backend` (a key of BACKENDS) from its config
    section detect.<backend>."""
    return BACKENDS[backend].from_config(section)
