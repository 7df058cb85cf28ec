"""The frame analysis against closed forms: beams whose answers are in every handbook."""

import pytest
from structural_beams import CLAMP, E, PIN, ROLLER, beam, rectangle

from bridgetwin.core.errors import StructuralError
from bridgetwin.structural.handcalc import continuous_beam
from bridgetwin.structural.solve import permanent_cases, solve

Q, L = 12e3, 25.0
EI = E * rectangle().iy


def _dead_load(model):
    return solve(model, permanent_cases(model), {"G": {"self-weight": 1.0}}).combos["G"]


def test_a_simply_supported_beam_under_udl():
    result = _dead_load(beam([L], [PIN, ROLLER], Q))
    assert result.deck_moment.max() == pytest.approx(Q * L**2 / 8, rel=1e-6)
    assert -result.deck_deflection.min() == pytest.approx(5 * Q * L**4 / (384 * EI), rel=1e-6)
    assert result.reaction_sum == pytest.approx(Q * L, rel=1e-9)


def test_a_two_span_continuous_beam_carries_five_eighths_on_the_middle_support():
    result = _dead_load(beam([L, L], [PIN, ROLLER, ROLLER], Q))
    middle = result.reactions[1][2]
    assert middle == pytest.approx(1.25 * Q * L, rel=1e-6)
    assert result.deck_moment.min() == pytest.approx(-Q * L**2 / 8, rel=1e-6)


def test_a_cantilever():
    result = _dead_load(beam([L], [CLAMP, None], Q))
    assert result.deck_moment.min() == pytest.approx(-Q * L**2 / 2, rel=1e-6)
    assert -result.deck_deflection.min() == pytest.approx(Q * L**4 / (8 * EI), rel=1e-6)


def test_the_reactions_sum_to_the_load():
    result = _dead_load(beam([L, 1.2 * L, 0.8 * L], [PIN, ROLLER, ROLLER, ROLLER], Q))
    assert abs(result.reaction_sum - result.total_load) / result.total_load <= 1e-6


def test_the_hand_three_moment_model_agrees_with_the_frame():
    spans = [30.0, 40.0, 30.0]
    result = _dead_load(beam(spans, [PIN, ROLLER, ROLLER, ROLLER], Q))
    hand = continuous_beam(spans, Q)
    for k, value in enumerate(hand.reactions):
        assert result.reactions[k][2] == pytest.approx(value, rel=1e-6)


def test_a_beam_on_rollers_only_is_reported_as_a_mechanism():
    model = beam([L], [ROLLER, ROLLER], Q)
    with pytest.raises(StructuralError, match="mechanism.*along x.*beam"):
        _dead_load(model)
