"""The run's cache (photoagent/memo.py): what it keeps is what was computed, a changed
input is computed again, and a damaged entry is never trusted."""

from __future__ import annotations

import numpy as np

from photoagent import memo


def test_kept_arrays_are_read_back_and_a_new_key_replaces_them(tmp_path):
    calls = []

    def compute(value):
        def run():
            calls.append(value)
            return {"a": np.arange(value), "scalar": np.asarray(0.5 * value)}
        return run

    key = memo.digest(np.arange(3), {"voxel_m": 0.03})
    first = memo.arrays(tmp_path, "thing", key, compute(4))
    again = memo.arrays(tmp_path, "thing", key, compute(99))
    assert calls == [4] and np.array_equal(again["a"], np.arange(4)) and again["scalar"] == 2.0
    assert np.array_equal(first["a"], again["a"])
    other = memo.digest(np.arange(3), {"voxel_m": 0.02})  # a setting changed: a new entry
    assert other != key
    assert memo.arrays(tmp_path, "thing", other, compute(2))["a"].tolist() == [0, 1]
    assert calls == [4, 2] and len(list(tmp_path.glob("thing-*.npz"))) == 1


def test_a_damaged_entry_is_computed_again(tmp_path):
    key = memo.digest("x")
    memo.arrays(tmp_path, "thing", key, lambda: {"a": np.ones(3)})
    (entry,) = tmp_path.glob("thing-*.npz")
    entry.write_bytes(entry.read_bytes()[:20])  # cut short, as by a full disk
    assert memo.arrays(tmp_path, "thing", key, lambda: {"a": np.zeros(2)})["a"].tolist() == [0, 0]


def test_digests_tell_arrays_apart_by_dtype_and_shape():
    assert memo.digest(np.zeros(4)) != memo.digest(np.zeros((2, 2)))
    assert memo.digest(np.zeros(4)) != memo.digest(np.zeros(4, np.float32))
    assert memo.digest({"a": 1, "b": 2}) == memo.digest({"b": 2, "a": 1})
