"""θ of many episodes at once, exactly as FiniteGameTask.sample_theta draws each.

sample_theta seeds a Generator from SeedSequence(root, spawn_key=(stream,)) and takes one
`choice` over Θ with the prior's probabilities. Seeding costs tens of microseconds an episode,
which on a two-step game is more than the episode itself. The draw is a fixed function of the
root: numpy's SeedSequence hash (its pool of four 32-bit words, mixed and expanded to PCG64's
seed and increment), PCG64's first output, the double (output >> 11)·2⁻⁵³, and `choice`'s
inverse-CDF search of it. `ThetaDraws` computes the hash for a batch of roots with vectorized
uint32 arithmetic (which wraps as numpy's C code does) and the rest per root, and
tests/test_fast_play.py checks it against sample_theta root by root. Roots of 2¹²⁸ and more
(a sealed test split's, which a learner's environment never plays) are drawn by sample_theta
itself.
"""

from __future__ import annotations

import numpy as np

_INIT_A, _MULT_A, _INIT_B, _MULT_B = 0x43B0D7E5, 0x931E8875, 0x8B51F9DD, 0x58F38DED
_MIX_L, _MIX_R = np.uint32(0xCA01F9DD), np.uint32(0x4973F715)
_M32, _M64, _M128 = 0xFFFFFFFF, (1 << 64) - 1, (1 << 128) - 1
_PCG_MULT = (2549297995355413924 << 64) + 4865540595714422341
_POOL = 4


class _Hash:
    """SeedSequence's hash constant, which steps the same way for every seed."""

    def __init__(self, init: int, mult: int):
        self.value, self.mult = init, mult

    def mix(self, words):
        """hashmix: words ^ h, h *= mult, times h, xor-shift (arrays of uint32, or one int)."""
        words = words ^ np.uint32(self.value)
        self.value = (self.value * self.mult) & _M32
        words = words * np.uint32(self.value)
        return words ^ (words >> np.uint32(16))


def _mix(x, y):
    result = _MIX_L * x - _MIX_R * y
    return result ^ (result >> np.uint32(16))


def seed_states(roots: list[int], spawn_key: int) -> np.ndarray:
    """[B, 4] uint64: SeedSequence(root, spawn_key=(spawn_key,)).generate_state(4, np.uint64) per root
    (roots below 2¹²⁸: four entropy words, zero-padded as SeedSequence pads them before a spawn key)."""
    words = np.array([[(r >> (32 * j)) & _M32 for r in roots] for j in range(_POOL)], dtype=np.uint32)
    with np.errstate(over="ignore"):
        h = _Hash(_INIT_A, _MULT_A)
        pool = [h.mix(words[i]) for i in range(_POOL)]
        for src in range(_POOL):
            for dst in range(_POOL):
                if src != dst:
                    pool[dst] = _mix(pool[dst], h.mix(pool[src]))
        for dst in range(_POOL):
            pool[dst] = _mix(pool[dst], h.mix(np.uint32(spawn_key)))
        h = _Hash(_INIT_B, _MULT_B)
        out = np.stack([h.mix(pool[i % _POOL]) for i in range(2 * _POOL)], axis=1)
    return out.astype("<u4").view("<u8")


def first_double(state) -> float:
    """The first `Generator.random()` of PCG64 seeded with `state` (seed_states' row, as Python ints)."""
    s0, s1, i0, i1 = state
    inc = ((((i0 << 64) | i1) << 1) | 1) & _M128
    s = (inc + ((s0 << 64) | s1)) & _M128
    s = (s * _PCG_MULT + inc) & _M128
    s = (s * _PCG_MULT + inc) & _M128
    x, rot = ((s >> 64) ^ s) & _M64, s >> 122
    return ((((x >> rot) | (x << ((64 - rot) & 63))) & _M64) >> 11) * (1.0 / 9007199254740992.0)


class ThetaDraws:
    """θ of episode roots, batch by batch: `theta(root, upcoming)` where upcoming() lists the roots
    that follow (drawn together with `root` when `root` is not drawn yet)."""

    def __init__(self, task, stream: int, batch: int = 1024):
        self.task, self.stream, self.batch = task, stream, batch
        prior = task._prior
        self.cdf = prior.cumsum()
        self.cdf /= self.cdf[-1]
        self.drawn: dict[int, int] = {}

    def theta(self, root: int, upcoming) -> int:
        found = self.drawn.pop(root, None)
        if found is not None:
            return found
        if root >> 128:
            return self.task.sample_theta(root)
        roots = [root, *(r for r in upcoming(self.batch - 1) if not r >> 128)]
        uniforms = [first_double(row) for row in seed_states(roots, self.stream).tolist()]
        self.drawn = dict(zip(roots, self.cdf.searchsorted(uniforms, side="right").tolist(), strict=True))
        return self.drawn.pop(root)
