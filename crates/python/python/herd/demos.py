"""Demo files as numpy: herd's MCAP files and the reference's ``.npz`` files.

Every function returns a dict in the reference layout (the HER buffer's): ``obs``
``(E, T+1, O)``, ``achieved_goal`` ``(E, T+1, G)``, ``desired_goal`` ``(E, T, G)``, ``acs``
``(E, T, A)``, ``rewards``, ``is_success``, ``terminated`` ``(E, T)``, ``truncated`` ``(E,)``,
float32 and bool, plus ``meta`` (the file's metadata) and ``seeds``. When the episodes differ
in length each array key holds a list of per-episode arrays instead.
"""

from __future__ import annotations

import os
from typing import Any

import numpy as np

from . import _herd

_STEP_KEYS = ("obs", "achieved_goal", "desired_goal", "acs", "rewards", "is_success", "terminated")


def _stack(meta: dict, episodes: list[dict]) -> dict[str, Any]:
    out: dict[str, Any] = {"meta": meta, "seeds": [e["seed"] for e in episodes]}
    same_length = len({len(e["acs"]) for e in episodes}) <= 1
    for key in _STEP_KEYS:
        arrays = [e[key] for e in episodes]
        out[key] = np.stack(arrays) if same_length and arrays else arrays
    out["truncated"] = np.array([e["truncated"] for e in episodes], dtype=bool)
    return out


def load(path: str | os.PathLike) -> dict[str, Any]:
    """The episodes of a herd MCAP demo or recording file, and its metadata."""
    meta, episodes = _herd.load_demos(os.fspath(path))
    return _stack(meta, episodes)


def from_reference_npz(
    path: str | os.PathLike, task: str, n_blocks: int | None = None, urdf: str | None = None
) -> dict[str, Any]:
    """The episodes of a reference ``.npz`` demo file for ``task`` (``pick_place``, ...).

    Reads the reference's own layout (``acs``, ``obs`` and ``info`` with per-step dicts, as
    its data-generation script saves them) or the stacked numeric one. The pickled arrays are
    read in Rust without executing them: anything but numpy arrays and plain values is
    refused with ``herd.HerdError``.
    """
    meta, episodes = _herd.from_reference_npz(os.fspath(path), task, n_blocks=n_blocks, urdf=urdf)
    return _stack(meta, episodes)


def _episodes(demos: dict[str, Any]) -> list[dict[str, Any]]:
    n = len(demos["acs"])
    seeds = demos.get("seeds") or [None] * n
    missing = [k for k in _STEP_KEYS if k != "rewards" and k not in demos]
    if missing:
        raise ValueError(f"demos: missing keys {missing}")
    episodes = []
    for e in range(n):
        success = np.ascontiguousarray(demos["is_success"][e], dtype=bool)
        rewards = demos["rewards"][e] if "rewards" in demos else success.astype(np.float32) - 1.0
        episode = {
            key: np.ascontiguousarray(demos[key][e], dtype=np.float32)
            for key in ("obs", "achieved_goal", "desired_goal", "acs")
        }
        episode["rewards"] = np.ascontiguousarray(rewards, dtype=np.float32)
        episode["is_success"] = success
        episode["terminated"] = np.ascontiguousarray(demos["terminated"][e], dtype=bool)
        truncated = demos.get("truncated")
        episode["truncated"] = bool(truncated[e]) if truncated is not None else True
        episode["seed"] = None if seeds[e] is None else int(seeds[e])
        episodes.append(episode)
    return episodes


def save(
    path: str | os.PathLike,
    demos: dict[str, Any],
    task: str | None = None,
    n_blocks: int | None = None,
    overwrite: bool = False,
) -> dict[str, int]:
    """Writes demos (the dict ``load`` returns, or one built the same way) as a herd MCAP file.

    ``task`` defaults to ``demos["meta"]["task"]``; an existing ``path`` is refused unless
    ``overwrite=True``. Returns the episodes, steps and bytes written.

    For the arm tasks the file records the environment settings the demos were made under
    (``meta["env_config"]``), which ``cargo xtask train`` compares with the run's: the settings
    of the file the demos were loaded from, none for demos imported from the reference's
    ``.npz`` (made in another simulator), and otherwise those of ``herd.make(task)``'s
    environment, where demos recorded in Python come from.
    """
    meta = demos.get("meta") or {}
    task = task or meta.get("task")
    if task is None:
        raise ValueError("demos.save: pass task= (no demos['meta']['task'])")
    if n_blocks is None and task == "stack" and "n_blocks" in meta.get("generator", {}):
        n_blocks = int(meta["generator"]["n_blocks"])
    n = None
    if task == "bit_flip":
        n = int(np.asarray(demos["obs"][0]).shape[-1])  # the number of bits
    env_config = meta.get("env_config")
    episodes, steps, size = _herd.save_demos(
        os.fspath(path),
        task,
        _episodes(demos),
        n_blocks=n_blocks,
        n=n,
        env_config=env_config,
        overwrite=overwrite,
    )
    return {"episodes": episodes, "steps": steps, "bytes": size}
