"""The law of the four Young's moduli pi_E = (E_prox1, E_prox2, E_dist1, E_dist2).

Each modulus is independent, with the material's mean m and standard deviation s:

* ``normal`` (the paper, Section 4.2): N(m, s), truncated below ``floor_fraction * m``
  (a modulus must be positive; draws at or below the floor are redrawn, and the number
  redrawn is reported).  P(E <= 0.05 m) = Phi(-0.95 m / s) ~ 1e-9 for beech.
* ``lognormal`` (timber codes: JCSS Probabilistic Model Code, Part 3.5 "Properties of
  timber", models the modulus of elasticity as lognormal): ln E ~ N(mu, sigma^2) with
  sigma^2 = ln(1 + (s/m)^2), mu = ln m - sigma^2 / 2, so that E has mean m and sd s.

Both the optimiser's sample (``topology.targets``) and the Monte Carlo checker draw
through ``ModuliLaw.sample``, so that they model the same robots; they use different
seeds.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

DISTRIBUTIONS = ("normal", "lognormal")


@dataclass(frozen=True)
class ModuliLaw:
    distribution: str
    mean: float
    std: float
    floor_fraction: float = 0.05

    @classmethod
    def from_material(cls, material):
        """From a spec's ``MaterialSpec`` or a result's ``material`` dict."""
        get = material.get if isinstance(material, dict) else \
            (lambda key, default=None: getattr(material, key, default))
        return cls(get("E_distribution", "normal") or "normal", float(get("E_mean_Pa")),
                   float(get("E_std_Pa")), float(get("E_floor_fraction", 0.05) or 0.0))

    def __post_init__(self):
        if self.distribution not in DISTRIBUTIONS:
            raise ValueError(f"E_distribution: expected one of {', '.join(DISTRIBUTIONS)}, "
                             f"got {self.distribution!r}")

    @property
    def log_params(self):
        """(mu, sigma) of ln E for the lognormal with this mean and sd."""
        s2 = math.log1p((self.std / self.mean) ** 2)
        return math.log(self.mean) - 0.5 * s2, math.sqrt(s2)

    def sample(self, rng, n):
        """(4, n) moduli and the number of normal draws redrawn below the floor."""
        if self.std == 0.0:
            return np.full((4, n), self.mean), 0
        if self.distribution == "lognormal":
            mu, sigma = self.log_params
            return np.exp(rng.normal(mu, sigma, (4, n))), 0
        e = rng.normal(self.mean, self.std, (4, n))
        floor = self.floor_fraction * self.mean
        redrawn = 0
        bad = e <= floor
        while bad.any():
            redrawn += int(bad.sum())
            e[bad] = rng.normal(self.mean, self.std, int(bad.sum()))
            bad = e <= floor
        return e, redrawn

    def describe(self):
        if self.distribution == "lognormal":
            mu, sigma = self.log_params
            return f"lognormal: ln E ~ N({mu:.6g}, {sigma:.6g}^2), mean {self.mean:.6g} Pa, " \
                   f"sd {self.std:.6g} Pa"
        return f"normal N({self.mean:.6g}, {self.std:.6g}^2) Pa, redrawn at or below " \
               f"{self.floor_fraction:g} * mean"

    def to_dict(self):
        return {"distribution": self.distribution, "E_mean_Pa": self.mean,
                "E_std_Pa": self.std, "floor_fraction": self.floor_fraction,
                "description": self.describe()}
