"""The law of the four moduli (``model.moduli``): Monte Carlo moments against the closed forms
of the truncated normal and the lognormal (scipy.stats), the floor, the redraw count.

Tolerances: 5 standard errors of the estimated quantity for n = 200 000 draws per modulus
(a false alarm about once in 3.5 million runs; a wrong law misses by far more)."""
import math

import numpy as np
import pytest
from scipy import stats

from robecolo_nlp.model.moduli import ModuliLaw

N = 200_000
M, S = 12772e6, 2043.5e6


def _within(sample_values, expected, sd, z=5.0):
    """|estimate - expected| <= z standard errors of a mean of len(sample_values) draws."""
    err = abs(float(np.mean(sample_values)) - expected)
    assert err <= z * sd / math.sqrt(np.size(sample_values)), (err, sd)


def test_the_lognormal_has_the_materials_mean_and_sd():
    law = ModuliLaw("lognormal", M, S)
    e, redrawn = law.sample(np.random.default_rng(1), N)
    assert e.shape == (4, N) and redrawn == 0 and e.min() > 0
    mu, sigma = law.log_params
    ref = stats.lognorm(s=sigma, scale=math.exp(mu))
    assert ref.mean() == pytest.approx(M, rel=1e-12) and ref.std() == pytest.approx(S, rel=1e-12)
    # the fourth central moment of E / m from the raw moments exp(k mu' + k^2 sigma^2 / 2)
    raw = [math.exp(k * (mu - math.log(M)) + k * k * sigma * sigma / 2) for k in range(5)]
    m4 = raw[4] - 4 * raw[3] + 6 * raw[2] - 3
    cv = S / M
    for row in e:
        _within(row, M, S)
        _within(np.log(row), mu, sigma)
        # the variance: (E / m - 1)^2 has mean cv^2 and variance m4 - cv^4
        _within((row / M - 1.0) ** 2, cv * cv, math.sqrt(m4 - cv ** 4))


def test_the_truncated_normal_against_its_closed_form_and_its_redraws():
    """A deep truncation (floor at 0.9 m, sd 0.3 m: 37 % below the floor) makes the
    truncated law far from the normal one, so that the closed form is really tested."""
    m, s, floor = 1.0, 0.3, 0.9
    law = ModuliLaw("normal", m, s, floor_fraction=floor)
    e, redrawn = law.sample(np.random.default_rng(2), N)
    assert e.min() > floor * m
    ref = stats.truncnorm((floor * m - m) / s, np.inf, loc=m, scale=s)
    for row in e:
        _within(row, ref.mean(), ref.std())
    # each draw is redrawn until it lands above the floor: a geometric number of redraws,
    # mean q / (1 - q) per value, q = P(N(m, s) <= floor m)
    q = stats.norm(m, s).cdf(floor * m)
    per_value = q / (1 - q)
    sd_per_value = math.sqrt(q) / (1 - q)
    assert abs(redrawn / (4 * N) - per_value) <= 5 * sd_per_value / math.sqrt(4 * N)


def test_the_shipped_beech_is_almost_never_redrawn():
    law = ModuliLaw("normal", M, S)
    e, redrawn = law.sample(np.random.default_rng(3), N)
    # P(E <= 0.05 m) = Phi(-0.95 m / s) = 1.4e-9 per draw for beech (s / m = 0.16): 0.001
    # redraws expected in these 800 000 draws (the seed is fixed: none)
    assert stats.norm(M, S).cdf(0.05 * M) < 2e-9 and redrawn == 0
    for row in e:
        _within(row, M, S)


def test_a_deterministic_material_and_the_readers():
    e, redrawn = ModuliLaw("normal", M, 0.0).sample(np.random.default_rng(4), 7)
    assert redrawn == 0 and np.all(e == M) and e.shape == (4, 7)
    from_dict = ModuliLaw.from_material({"E_mean_Pa": M, "E_std_Pa": S,
                                         "E_distribution": "lognormal"})
    assert from_dict == ModuliLaw("lognormal", M, S, 0.05)
    with pytest.raises(ValueError, match="E_distribution"):
        ModuliLaw("weibull", M, S)
