"""Observation and action spaces with the parts of gymnasium's Box and Discrete that environments use
(`shape`, `dtype`, `n`, `sample()`, `seed()`, `contains()`). When gymnasium is importable, maf.ParallelEnv
returns gymnasium's own spaces instead."""

from __future__ import annotations

from typing import Any, Optional, Sequence

import numpy as np

try:  # pragma: no cover - depends on what is installed
    import gymnasium.spaces as _gymnasium_spaces
except ImportError:
    _gymnasium_spaces = None


class Space:
    """A set of values with a seeded sampler."""

    def __init__(self, shape: Sequence[int], dtype: Any, seed: Optional[int] = None):
        self.shape = tuple(int(s) for s in shape)
        self.dtype = np.dtype(dtype)
        self.np_random = np.random.default_rng(seed)

    def seed(self, seed: Optional[int] = None) -> list:
        """Reseeds the sampler; returns the seed, as gymnasium does."""
        self.np_random = np.random.default_rng(seed)
        return [seed]

    def __contains__(self, x: Any) -> bool:
        return self.contains(x)


class Discrete(Space):
    """The integers 0 to n - 1."""

    def __init__(self, n: int, seed: Optional[int] = None):
        super().__init__((), np.int64, seed)
        self.n = int(n)

    def sample(self, mask: Optional[np.ndarray] = None) -> np.int64:
        if mask is not None:
            allowed = np.flatnonzero(np.asarray(mask, dtype=bool))
            return np.int64(self.np_random.choice(allowed)) if allowed.size else np.int64(0)
        return np.int64(self.np_random.integers(self.n))

    def contains(self, x: Any) -> bool:
        try:
            value = int(x)
        except (TypeError, ValueError):
            return False
        return value == x and 0 <= value < self.n

    def __repr__(self) -> str:
        return f"Discrete({self.n})"


class Box(Space):
    """Arrays of `shape` with every element between `low` and `high` (numbers, or arrays of `shape`)."""

    def __init__(self, low: Any, high: Any, shape: Sequence[int], dtype: Any = np.float32,
                 seed: Optional[int] = None):
        super().__init__(shape, dtype, seed)
        self.low = np.full(self.shape, low, dtype=self.dtype)
        self.high = np.full(self.shape, high, dtype=self.dtype)

    def sample(self) -> np.ndarray:
        low = np.where(np.isfinite(self.low), self.low, -1.0)  # unbounded sides sample from a unit range
        high = np.where(np.isfinite(self.high), self.high, 1.0)
        return self.np_random.uniform(low, high, self.shape).astype(self.dtype)

    def contains(self, x: Any) -> bool:
        a = np.asarray(x)
        return a.shape == self.shape and bool(np.all(a >= self.low) and np.all(a <= self.high))

    def __repr__(self) -> str:
        return f"Box({self.low.min()}, {self.high.max()}, {self.shape}, {self.dtype})"


def discrete(n: int) -> Any:
    """gymnasium's Discrete(n) when gymnasium is importable, else maf's."""
    return _gymnasium_spaces.Discrete(n) if _gymnasium_spaces is not None else Discrete(n)


def box(low: Any, high: Any, shape: Sequence[int], dtype: Any = np.float32) -> Any:
    """gymnasium's Box when gymnasium is importable, else maf's; `low` and `high` are numbers or arrays of
    `shape`."""
    if _gymnasium_spaces is not None:
        return _gymnasium_spaces.Box(np.asarray(low, dtype=dtype) if np.ndim(low) else low,
                                     np.asarray(high, dtype=dtype) if np.ndim(high) else high, tuple(shape), dtype)
    return Box(low, high, shape, dtype)
