"""The sewer ↔ street exchange law (physics/manhole.py): regimes, continuity, monotony, Rubinato's table, the limiter."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from floodsph.analysis.references import data_dir
from floodsph.physics.manhole import (
    REGIME_FREE_WEIR,
    REGIME_NONE,
    REGIME_ORIFICE_DOWN,
    REGIME_ORIFICE_UP,
    REGIME_SUBMERGED_WEIR,
    ExchangeLaw,
    ExchangeLimiter,
    exchange,
)
from floodsph.validation.exchange import RUBINATO_STEADY, ratio_table, rubinato_ratios

G = 9.81
D = 0.24  # Rubinato's manhole
A = math.pi * D * D / 4
W = math.pi * D
Z = 0.478
RUBINATO = Path(__file__).resolve().parents[2] / "shared" / "data" / "validation" / "rubinato2017_manhole_exchange_steady.csv"


def test_each_regime_gives_its_published_equation_and_sign():
    law = ExchangeLaw()
    r2g = math.sqrt(2 * G)
    hs = 0.01
    # sewer → wet street (eq. 4): H1 above the level
    q, reg = exchange(Z + hs + 0.04, Z + hs, Z, A, W)
    assert reg == REGIME_ORIFICE_UP and q == pytest.approx(0.167 * A * r2g * math.sqrt(0.04), rel=1e-12)
    # sewer → dry street: H2 = Z
    q, reg = exchange(Z + 0.03, Z - 0.2, Z, A, W)
    assert reg == REGIME_ORIFICE_UP and q == pytest.approx(0.167 * A * r2g * math.sqrt(0.03), rel=1e-12)
    # street → sewer, sewer below the crest (eq. 1)
    q, reg = exchange(Z - 0.3, Z + hs, Z, A, W)
    assert reg == REGIME_FREE_WEIR and q == pytest.approx(-(2 / 3) * 0.54 * W * r2g * hs**1.5, rel=1e-12)
    # street → sewer, sewer above the crest by more than the band (eq. 2)
    h1 = Z + 0.004
    q, reg = exchange(h1, Z + hs, Z, A, W)
    assert reg == REGIME_SUBMERGED_WEIR
    assert q == pytest.approx(-0.056 * W * r2g * hs * math.sqrt(Z + hs - h1), rel=1e-12)
    # deep street over a sewer below the crest: the full opening as an orifice
    q, reg = exchange(Z - 0.3, Z + 0.5, Z, A, W)
    assert reg == REGIME_ORIFICE_DOWN and q == pytest.approx(-0.167 * A * r2g * math.sqrt(0.5), rel=1e-12)
    # dry street, sewer below it: nothing
    q, reg = exchange(Z - 0.01, Z, Z, A, W)
    assert reg == REGIME_NONE and q == 0.0
    assert law.discharge(Z - 0.3, Z + hs, Z, A, W) == exchange(Z - 0.3, Z + hs, Z, A, W)[0]


def _jump(law, h1, h2, z=Z, a=A, w=W, dh=1e-12, along="h1"):
    """|Q(x + dh) − Q(x − dh)| across the point (h1, h2), moving H1 or H2."""
    if along == "h1":
        lo, hi = exchange(h1 - dh, h2, z, a, w, law)[0], exchange(h1 + dh, h2, z, a, w, law)[0]
    else:
        lo, hi = exchange(h1, h2 - dh, z, a, w, law)[0], exchange(h1, h2 + dh, z, a, w, law)[0]
    return abs(float(hi) - float(lo))


# a jump of the published equations at these boundaries is ≥ 1e-4 m³/s; a continuous law moves by
# ≲ √(2g · 2·10⁻¹²) · (A + w) ≈ 10⁻⁵ m³/s across 2·10⁻¹² m of head
CONTINUITY_TOL = 2e-5

areas = st.floats(0.01, 1.0)
depths = st.floats(0.01, 0.5)


@settings(max_examples=300, deadline=None)
@given(area=areas, hs=depths)
def test_discharge_is_continuous_where_the_sewer_reaches_the_crest(area, hs):
    w = 2 * math.sqrt(math.pi * area)
    assert _jump(ExchangeLaw(), Z, Z + hs, a=area, w=w) < CONTINUITY_TOL * (area + w)


@settings(max_examples=300, deadline=None)
@given(area=areas, hs=depths)
def test_discharge_is_continuous_where_the_sewer_reaches_the_street_level(area, hs):
    w = 2 * math.sqrt(math.pi * area)
    assert _jump(ExchangeLaw(), Z + hs, Z + hs, a=area, w=w) < CONTINUITY_TOL * (area + w)


@settings(max_examples=300, deadline=None)
@given(area=areas, h1=st.floats(-0.5, 0.5))
def test_discharge_is_continuous_where_the_street_gets_wet(area, h1):
    w = 2 * math.sqrt(math.pi * area)
    assert _jump(ExchangeLaw(), Z + h1, Z, a=area, w=w, along="h2") < CONTINUITY_TOL * (area + w)


def test_the_published_equations_alone_jump_at_the_crest_which_the_blend_removes():
    """The check above can fail: without the band (ε → 0) eq. 1 → eq. 2 jumps by (0.36 − 0.056) w √(2g) h_s^1.5
    (h_s below the weir → orifice switch at ≈ 0.46 A/w = 2.8 cm)."""
    hs = 0.02
    sharp = ExchangeLaw(transition_head_m=1e-15)
    expected = ((2 / 3) * 0.54 - 0.056) * W * math.sqrt(2 * G) * hs**1.5
    assert _jump(sharp, Z, Z + hs, dh=1e-13) == pytest.approx(expected, rel=1e-3)
    assert _jump(ExchangeLaw(), Z, Z + hs) < 1e-3 * expected


@settings(max_examples=500, deadline=None)
@given(h1=st.floats(-0.5, 1.0), dh1=st.floats(0.0, 0.2), h2=st.floats(-0.1, 0.6), dh2=st.floats(0.0, 0.2))
def test_more_sewer_head_pushes_up_and_more_street_water_pushes_down(h1, dh1, h2, dh2):
    """Q (> 0 up) never falls when H1 rises, and never rises when H2 rises (default coefficients)."""
    q = lambda a, b: float(exchange(Z + a, Z + b, Z, A, W)[0])  # noqa: E731
    assert q(h1 + dh1, h2) >= q(h1, h2) - 1e-15
    assert q(h1, h2 + dh2) <= q(h1, h2) + 1e-15


def test_arrays_of_manholes_give_each_its_own_discharge():
    h1 = np.array([Z + 0.1, Z - 0.3, Z + 0.004, Z])
    h2 = np.array([Z + 0.01, Z + 0.01, Z + 0.01, Z])
    q, reg = exchange(h1, h2, Z, A, W)
    for k in range(4):
        qk, rk = exchange(h1[k], h2[k], Z, A, W)
        assert q[k] == qk and reg[k] == rk
    assert list(reg) == [REGIME_ORIFICE_UP, REGIME_FREE_WEIR, REGIME_SUBMERGED_WEIR, REGIME_NONE]


@pytest.mark.parametrize("field", ["orifice", "free_weir", "submerged_weir", "transition_head_m", "g"])
@pytest.mark.parametrize("value", [0.0, -0.1, math.nan, math.inf])
def test_a_bad_coefficient_is_refused_by_name(field, value):
    with pytest.raises(ValueError, match=field):
        ExchangeLaw(**{field: value})


@pytest.mark.skipif(not RUBINATO.exists(), reason="needs ../shared/data/validation")
def test_the_packaged_rubinato_table_is_the_shared_one():
    assert (data_dir() / RUBINATO_STEADY).read_bytes() == RUBINATO.read_bytes()


def test_the_law_over_rubinatos_steady_tests_gives_the_ratios_their_zero_intercept_fits_imply():
    """Rubinato's Table 3 coefficients are slopes of fits with intercepts, so the laws without them give
    1.08–1.18 (S1), 0.77–0.83 (S2), 1.6–2.5 (S3), 1.8–3.1 (S4) of the measured discharge
    (../shared/docs/METHOD.md, S4 with its own C_o = 0.160; the one C_o = 0.167 here scales S4 by
    0.167/0.160). S2's first test has the pipe head exactly at the crest: the blend band makes it a free
    weir, ≈ 5× its measurement (the measurements themselves drop that steeply)."""
    s4 = 0.167 / 0.160
    bounds = {"S1": (1.08, 1.18), "S2": (0.77, 0.83), "S3": (1.58, 2.5), "S4": (1.8 * s4, 3.1 * s4)}
    rows = rubinato_ratios()
    assert len(rows) == 36 and sorted({r["scenario"] for r in rows}) == ["S1", "S2", "S3", "S4"]
    for row in rows:
        assert row["upward"] == (row["scenario"] in ("S3", "S4"))
        above = row["head_above_crest_m"]
        if row["scenario"] == "S2" and above < ExchangeLaw().transition_head_m:
            assert row["regime"] == "free_weir" and row["ratio"] == pytest.approx(4.9, abs=0.1)
            continue
        lo, hi = bounds[row["scenario"]]
        assert lo <= row["ratio"] <= hi, row
    assert len(ratio_table(rows)) == 2 + 4


def test_limiter_relaxes_damps_a_reversal_and_caps_both_ways():
    lim = ExchangeLimiter()
    big = 1e9
    # relaxation: 0.8 new + 0.2 old
    assert lim.limit(1.0, 0.5, 1.0, big, 0.0, big) == pytest.approx(0.9)
    # a change of sign is halved: 0.8·(−1) + 0.2·0.5 = −0.7 → −0.35
    assert lim.limit(-1.0, 0.5, 1.0, big, 0.0, big) == pytest.approx(-0.35)
    # upward: at most what the node holds plus its inflow over Δt (2 m³ + 0.5 m³/s · 2 s over 2 s)
    assert lim.limit(10.0, 10.0, 2.0, 2.0, 0.5, big) == pytest.approx(1.5)
    # downward: at most the water over the opening (0.3 m³ over 0.5 s)
    assert lim.limit(-10.0, -10.0, 0.5, big, 0.0, 0.3) == pytest.approx(-0.6)
    # a node emptying faster than it fills gives nothing
    assert lim.limit(1.0, 1.0, 1.0, 0.1, -5.0, big) == 0.0
    with pytest.raises(ValueError, match="relaxation"):
        ExchangeLimiter(relaxation=0.0)
    with pytest.raises(ValueError, match="interval"):
        lim.limit(1.0, 1.0, 0.0, big, 0.0, big)
