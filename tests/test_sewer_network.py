"""SewerNetwork (coupling/swmm.py): SWMM stepped at its own routing step, the exchange's books against SWMM's, clear errors."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from floodsph.coupling.swmm import OUTPUT_NAME, REPORT_NAME, SewerNetwork, SewerNetworkError

NETWORK = Path(__file__).parent / "data" / "surcharge_network.inp"  # ROUTING_STEP 0.5 s, 10 min


def _run(tmp_path, schedule, name="run"):
    """Run the test network with the exchange Q(t) [m³/s] (> 0 up into the street) at manhole M1."""
    with SewerNetwork(NETWORK, ["M1"], tmp_path / name) as net:
        times, heads = [], []
        while not net.finished:
            net.set_exchange([schedule(net.time_s)])
            times.append(net.step())
            heads.append(net.heads()[0])
        books = net.close()
    return books, np.array(times), np.array(heads)


def test_network_steps_at_its_sub_second_routing_step_to_its_end_time_and_writes_its_files_in_the_run_folder(tmp_path):
    books, times, heads = _run(tmp_path, lambda t: 0.0)
    assert np.allclose(np.diff(np.r_[0.0, times]), 0.5, atol=1e-9)
    assert times[-1] == pytest.approx(600.0, abs=1e-9) and books["steps"] == 1200
    assert np.all(heads >= 0.8 - 1e-9)  # M1's invert
    assert (tmp_path / "run" / REPORT_NAME).stat().st_size > 0 and (tmp_path / "run" / OUTPUT_NAME).exists()
    assert math.isfinite(books["flow_routing_error_pct"])


def test_books_of_a_smooth_exchange_equal_swmms_lateral_inflow_volume(tmp_path):
    """Down into the sewer for 4 min, then up for 4 min, smoothly: the volumes booked here match the
    lateral inflow SWMM booked for the node within 0.1 %."""
    def q(t):
        return -0.01 * math.sin(math.pi * t / 240.0) if t < 240 else 0.004 * math.sin(math.pi * (t - 240) / 240.0) ** 2 \
            if t < 480 else 0.0
    books, _, _ = _run(tmp_path, q)
    m1 = books["nodes"]["M1"]
    assert m1["volume_from_street_m3"] == pytest.approx(0.01 * 480 / math.pi, rel=1e-3)
    assert m1["volume_to_street_m3"] == pytest.approx(0.004 * 120, rel=1e-3)
    net_into_sewer = m1["volume_from_street_m3"] - m1["volume_to_street_m3"]
    assert m1["swmm_lateral_inflow_m3"] == pytest.approx(net_into_sewer, rel=1e-3)


def test_swmm_books_a_jump_of_the_exchange_with_the_trapezoid_rule(tmp_path):
    """A step change of the inflow is booked by SWMM as half of it over the step where it happens: a
    pulse of 0.01 m³/s from 100 s to the end (600 s) is 5 m³ here and 5 − ½·0.01·0.5 m³ in SWMM. (A coupler
    must therefore change the exchange smoothly — relaxation does — for the two books to agree.)"""
    books, _, _ = _run(tmp_path, lambda t: -0.01 if t >= 100 else 0.0)
    m1 = books["nodes"]["M1"]
    assert m1["volume_from_street_m3"] == pytest.approx(5.0, rel=1e-9)
    assert m1["swmm_lateral_inflow_m3"] == pytest.approx(5.0 - 0.5 * 0.01 * 0.5, rel=1e-9)


def test_a_missing_file_an_unknown_node_and_a_second_simulation_are_refused_clearly(tmp_path):
    with pytest.raises(SewerNetworkError, match="not found"):
        SewerNetwork(tmp_path / "none.inp", ["M1"], tmp_path / "run")
    with pytest.raises(SewerNetworkError, match="twice"):
        SewerNetwork(NETWORK, ["M1", "M1"], tmp_path / "run")
    with pytest.raises(SewerNetworkError, match=r"\['MX'\] not in"):
        SewerNetwork(NETWORK, ["M1", "MX"], tmp_path / "run").start()
    with SewerNetwork(NETWORK, ["M1"], tmp_path / "a") as first:
        with pytest.raises(SewerNetworkError, match="one SWMM simulation per process"):
            SewerNetwork(NETWORK, ["M1"], tmp_path / "b").start()
        first.set_exchange([0.0])
        first.step()
    with pytest.raises(SewerNetworkError, match="non-finite"):
        with SewerNetwork(NETWORK, ["M1"], tmp_path / "c") as net:
            net.set_exchange([math.nan])
    assert NETWORK.read_text().startswith("[TITLE]")  # the .inp is only read
