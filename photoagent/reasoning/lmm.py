"""The one interface to a large multimodal model (DESIGN.md §5): any OpenAI-compatible
chat-completions server through the official `openai` client (GPT-4.1, or a local vLLM,
Ollama or llama.cpp server), or `replay` from the records of an earlier run.

`LMM.ask` sends a system prompt, a user text and PNG images (as base64 data URLs), asks
for JSON matching a pydantic model's schema, validates the answer, and retries a
malformed answer, a timeout or a connection error a bounded number of times with
exponential backoff. A refusal is final. Every attempt is recorded as one JSON file in
the record folder, `NNNN-<name>.json` with the request (images as their sha256), the raw
response or the error; `replay` answers each request from the record whose request key
(the sha256 of the recorded request) matches, so a rerun is reproducible offline.
"""

from __future__ import annotations

import base64
import hashlib
import json
import os
import time
from pathlib import Path
from typing import Any, TypeVar

from pydantic import BaseModel, ValidationError

from photoagent.errors import InputError, LMMError
from photoagent.rundir import atomic_write_text

Answer = TypeVar("Answer", bound=BaseModel)




def request_key(request: dict[str, Any]) -> str:
    return hashlib.sha256(json.dumps(request, sort_keys=True).encode()).hexdigest()


class LMM:
    """`conf` is the `lmm` config section; records go to (and replays come from) folders."""

    def __init__(self, conf: dict[str, Any], record_dir: Path, replay_dir: Path | None = None
                 ) -> None:
        self.conf = conf
        self.record_dir = record_dir
        self.replay_dir = replay_dir
        self._count = 0
        self._client = None
        self._replay: dict[str, dict[str, Any]] = {}
        if replay_dir is not None:
            self._replay = _load_records(replay_dir)

    def ask(self, name: str, system: str, text: str, images: list[bytes],
            schema: type[Answer], check: Any = None) -> tuple[Answer, dict[str, Any]]:
        """The validated answer and a summary (model, attempts, key). `check(answer)` may
        raise ValueError to reject an answer that is valid JSON but wrong for the scene."""
        content: list[dict[str, Any]] = [{"type": "text", "text": text}]
        content += [{"type": "image_url", "image_url": {
            "url": "data:image/png;base64," + base64.b64encode(png).decode()}}
            for png in images]
        request = {
            "model": self.conf["model"],
            "temperature": self.conf["temperature"],
            "messages": [{"role": "system", "content": system},
                         {"role": "user", "content": content}],
            "response_format": {"type": "json_schema", "json_schema": {
                "name": schema.__name__, "schema": schema.model_json_schema(), "strict": False}},
        }
        recorded = _without_images(request)
        key = request_key(recorded)
        if self.replay_dir is not None:
            return self._answer_from_replay(name, key, recorded, schema, check)
        attempts = int(self.conf["max_attempts"])
        problems = []
        for attempt in range(1, attempts + 1):
            t0 = time.perf_counter()
            record: dict[str, Any] = {"name": name, "key": key, "attempt": attempt,
                                      "request": recorded}
            try:
                response = self._chat(request)
            except Exception as e:  # noqa: BLE001 - classified below, then recorded
                record.update(error=f"{type(e).__name__}: {e}",
                              seconds=round(time.perf_counter() - t0, 3))
                self._write(name, record)
                if not _is_transient(e):
                    raise LMMError(f"lmm: {self.conf['model']} at {self._base_url()}: "
                                   f"{type(e).__name__}: {e}") from None
                problems.append(f"attempt {attempt}: {type(e).__name__}")
                self._backoff(attempt, attempts)
                continue
            record.update(response=response, seconds=round(time.perf_counter() - t0, 3))
            self._write(name, record)
            message = response["choices"][0]["message"]
            if message.get("refusal"):
                raise LMMError(f"lmm: {self.conf['model']} refused: {message['refusal']} "
                               f"(recorded in {self.record_dir})")
            try:
                answer = _validate(message.get("content"), schema, check)
            except ValueError as e:
                problems.append(f"attempt {attempt}: malformed answer ({_short(e)})")
                self._backoff(attempt, attempts)
                continue
            return answer, {"model": self.conf["model"], "attempts": attempt, "key": key}
        raise LMMError(f"lmm: no valid answer from {self.conf['model']} at "
                       f"{self._base_url()} in {attempts} attempts: {'; '.join(problems)} "
                       f"(recorded in {self.record_dir})")

    # ---------------------------------------------------------------- internals

    def _answer_from_replay(self, name: str, key: str, recorded: dict[str, Any],
                            schema: type[Answer], check: Any) -> tuple[Answer, dict[str, Any]]:
        record = self._replay.get(key)
        if record is None:
            raise InputError(f"{self.replay_dir}: no recorded answer for this {name!r} request "
                             f"(key {key[:12]}); the prompt, images, model or detections "
                             "changed since it was recorded: rerun with --backend openai")
        self._write(name, record)
        message = record["response"]["choices"][0]["message"]
        try:
            answer = _validate(message.get("content"), schema, check)
        except ValueError as e:
            raise InputError(f"{self.replay_dir}: the recorded answer is invalid ({_short(e)})"
                             ) from None
        return answer, {"model": recorded["model"], "attempts": record["attempt"], "key": key,
                        "replayed": True}

    def _chat(self, request: dict[str, Any]) -> dict[str, Any]:
        if self._client is None:
            from openai import OpenAI

            self._client = OpenAI(base_url=self._base_url(), api_key=self._api_key(),
                                  timeout=float(self.conf["timeout_s"]), max_retries=0)
        completion = self._client.chat.completions.create(**request)
        return completion.model_dump(mode="json")

    def _base_url(self) -> str:
        return self.conf["base_url"] or os.environ.get("OPENAI_BASE_URL") \
            or "https://api.openai.com/v1"

    def _api_key(self) -> str:
        key = os.environ.get(self.conf["api_key_env"] or "", "")
        if key:
            return key
        if self.conf["base_url"]:
            return "none"  # local servers (vLLM, Ollama, llama.cpp) take any key
        raise InputError(f"config lmm.api_key_env: the environment variable "
                         f"{self.conf['api_key_env']!r} is not set (needed for "
                         f"{self._base_url()}); or set lmm.base_url to a local server")

    def _backoff(self, attempt: int, attempts: int) -> None:
        if attempt < attempts:
            time.sleep(float(self.conf["backoff_s"]) * 2 ** (attempt - 1))

    def _write(self, name: str, record: dict[str, Any]) -> None:
        self._count += 1
        self.record_dir.mkdir(parents=True, exist_ok=True)
        path = self.record_dir / f"{self._count:04d}-{name}.json"
        atomic_write_text(path, json.dumps(record, indent=1) + "\n")


def _validate(content: str | None, schema: type[Answer], check: Any) -> Answer:
    if not content:
        raise ValueError("empty content")
    try:
        answer = schema.model_validate_json(_strip_fence(content))
    except ValidationError as e:
        raise ValueError(str(e.errors()[0]["msg"]) + f" at {e.errors()[0]['loc']}") from None
    if check is not None:
        check(answer)
    return answer


def _strip_fence(content: str) -> str:
    """Some local servers wrap JSON in a Markdown code fence."""
    text = content.strip()
    if text.startswith("```"):
        text = text.split("\n", 1)[-1].rsplit("```", 1)[0]
    return text


def _short(e: Exception) -> str:
    return str(e).splitlines()[0][:160]


def _is_transient(e: Exception) -> bool:
    import openai

    if isinstance(e, openai.APITimeoutError | openai.APIConnectionError):
        return True
    return isinstance(e, openai.APIStatusError) and (e.status_code == 429 or e.status_code >= 500)


def _without_images(request: dict[str, Any]) -> dict[str, Any]:
    """The request as recorded: each image data URL replaced by its sha256."""
    recorded = json.loads(json.dumps(request))
    for message in recorded["messages"]:
        if isinstance(message["content"], list):
            for part in message["content"]:
                if part["type"] == "image_url":
                    data = part["image_url"]["url"].split(",", 1)[1].encode()
                    part["image_url"]["url"] = "sha256:" + hashlib.sha256(
                        base64.b64decode(data)).hexdigest()
    return recorded


def _load_records(folder: Path) -> dict[str, dict[str, Any]]:
    """The last successful response per request key in a record folder."""
    if not folder.is_dir():
        raise InputError(f"{folder}: no LMM records to replay (run once with --backend openai)")
    records = {}
    for path in sorted(folder.glob("*.json")):
        try:
            record = json.loads(path.read_text())
        except json.JSONDecodeError as e:
            raise InputError(f"{path}: corrupt LMM record ({e})") from None
        if "response" in record:
            records[record["key"]] = record
    return records
