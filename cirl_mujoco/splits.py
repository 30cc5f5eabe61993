"""Seed splits and the independent streams of one episode: what makes a score impossible to game.

An episode is named by a split and an index (`train` 0, 1, ...; `validation` ...; `test` ...). Its
*root seed* decides everything about it: θ, the scene's randomization, the world's noise. The root
is never handed to an agent. The robot and the human model each get a seed of their own, drawn
from the root through a stream nobody else uses, so neither can compute θ, the scene's draws or
the other's randomness from what it is given.

- `train` roots are the indices themselves (0, 1, ...), so the environments' default episodes are
  the ones earlier releases played.
- `validation` and `test` roots lie in ranges of their own (2⁶⁴ + i and 2·2⁶⁴ + i), disjoint from
  train's and from each other by construction (indices stop below 2⁶²).
- With a key (`CIRL_MUJOCO_TEST_KEY`, or the file named by `CIRL_MUJOCO_TEST_KEY_FILE` or
  `--test-key`) a test root is HMAC-SHA256(key, "test:i") placed above 2¹²⁸: nobody without the
  key can predict a test episode, nor tell which episode a robot seed belongs to. Results record
  the key's fingerprint, never the key. Without a key the test split is reproducible by anyone,
  which is what development needs, and results say `"sealed": false`.

Nothing here imports numpy's generators beyond SeedSequence, nor anything from sim or core.
"""

from __future__ import annotations

import hashlib
import hmac
import os
from pathlib import Path

import numpy as np

from cirl_mujoco.errors import UserError

SPLITS = ("train", "validation", "test")
MAX_INDEX = 2**62  # indices stay below this, so the unkeyed ranges cannot overlap
_BASE = {"train": 0, "validation": 2**64, "test": 2 * 2**64}
_KEYED_BASE = 2**128
KEY_ENV, KEY_FILE_ENV = "CIRL_MUJOCO_TEST_KEY", "CIRL_MUJOCO_TEST_KEY_FILE"
MIN_KEY_CHARS = 16  # a shorter key could be found by trying keys against published results

# Spawn keys of an episode's agent-facing streams (apart from every stream the task draws from).
_STREAMS = {"robot": 0x5201, "human": 0x4801, "population": 0x5001}


def check_split(split: str) -> str:
    if split not in SPLITS:
        raise UserError(f"--split must be one of {', '.join(SPLITS)}, got '{split}'")
    return split


def check_index(index: int) -> int:
    if isinstance(index, bool) or not isinstance(index, (int, np.integer)) or not 0 <= index < MAX_INDEX:
        raise UserError(f"seed must be an integer in [0, 2^62), got {index!r}")
    return int(index)


def episode_seed(split: str, index: int, key: str | None = None) -> int:
    """The root seed of episode `index` of `split` (see the module docstring). The key applies to
    the test split only: train and validation are always reproducible by anyone."""
    check_split(split)
    index = check_index(index)
    if key is not None and split == "test":
        digest = hmac.new(key.encode(), f"test:{index}".encode(), hashlib.sha256).digest()
        return _KEYED_BASE + int.from_bytes(digest, "big")
    return _BASE[split] + index


def agent_seed(root: int, who: str) -> int:
    """A seed in [0, 2⁶³) for `who` ("robot", "human", "population") drawn from the root through its
    own stream: independent of every other stream of the episode, and of the other agent's. 63 bits,
    so that every seeding API an agent may use (numpy, random, torch.manual_seed) takes it."""
    state = np.random.SeedSequence(int(root), spawn_key=(_STREAMS[who],)).generate_state(1, np.uint64)
    return int(state[0]) >> 1


def load_key(path: str | Path | None = None) -> str | None:
    """The test key: from `path` (--test-key), else $CIRL_MUJOCO_TEST_KEY_FILE, else
    $CIRL_MUJOCO_TEST_KEY; None when none is set. A key file that cannot be read, or a key shorter
    than MIN_KEY_CHARS, is a UserError."""
    path = path or os.environ.get(KEY_FILE_ENV)
    if path:
        try:
            key = Path(path).read_text(encoding="utf-8").strip()
        except (OSError, UnicodeDecodeError) as err:
            raise UserError(f"cannot read the test key file {path}: {getattr(err, 'strerror', None) or err}") from None
        where = f"the test key in {path}"
    else:
        key = os.environ.get(KEY_ENV)
        if key is None:
            return None
        key, where = key.strip(), f"${KEY_ENV}"
    if len(key) < MIN_KEY_CHARS:
        raise UserError(f"{where} is {len(key)} characters; a test key needs at least {MIN_KEY_CHARS}")
    return key


def fingerprint(key: str | None) -> str | None:
    """What results record of a key: 16 hex digits of a hash that cannot be turned back into it."""
    if key is None:
        return None
    return hashlib.sha256(b"cirl-mujoco test key\0" + key.encode()).hexdigest()[:16]


def split_record(split: str, key: str | None) -> dict:
    """The split fields every result carries."""
    sealed = key is not None and split == "test"
    return {"split": split, "sealed": sealed, "key_fingerprint": fingerprint(key) if sealed else None}


def scrubbed_environment() -> dict[str, str]:
    """This process's environment without the test key: what a sandboxed agent is started with."""
    return {k: v for k, v in os.environ.items() if k not in (KEY_ENV, KEY_FILE_ENV)}
