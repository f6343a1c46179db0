"""The crossing time t0: the exact root of eq. (1), and the paper's eq. (3) as printed."""

import math

import pytest
from hypothesis import given
from hypothesis import strategies as st

from hubowalk.crossing import crossing_exists, crossing_phase, crossing_phase_eq3


def cycloid_x(b, f, tau):
    """Eq. (1) of the paper, written out: the swing ankle's x~ at normalised time tau."""
    return (b + f) * (tau - math.sin(2 * math.pi * tau) / (2 * math.pi)) - b


@given(st.floats(1e-4, 0.6), st.floats(1e-4, 0.6), st.sampled_from([1.0, -1.0]))
def test_exact_crossing_is_a_root_of_eq1(b, f, sign):
    b, f = sign * b, sign * f
    tau0 = crossing_phase(b, f)
    assert 0.0 < tau0 < 1.0
    # the swing ankle is over the support ankle at t0: |x~| tiny compared with the stride
    assert abs(cycloid_x(b, f, tau0)) <= 1e-12 * (abs(b) + abs(f))
    # and t0 is found to 1e-9 s in a 5 s swing: the slope there bounds the time error
    slope = (b + f) * (1 - math.cos(2 * math.pi * tau0))
    assert abs(cycloid_x(b, f, tau0)) / abs(slope) * 5.0 < 1e-9


def test_equal_strides_cross_at_mid_swing():
    assert crossing_phase(0.15, 0.15) == pytest.approx(0.5, abs=1e-15)


def test_eq3_reproduces_the_printed_formula_and_its_errors():
    # docs/paper.md: at b/(b+f) = 0.2 eq. (3) gives 0.352 against the exact 0.336 ...
    assert crossing_phase_eq3(0.2, 0.8) == pytest.approx(0.3524, abs=1e-4)
    assert crossing_phase(0.2, 0.8) == pytest.approx(0.3363, abs=1e-4)
    # ... and for b > f takes the wrong branch: 0.352 where the crossing is at 0.664
    assert crossing_phase_eq3(0.8, 0.2) == pytest.approx(0.3524, abs=1e-4)
    assert crossing_phase(0.8, 0.2) == pytest.approx(0.6637, abs=1e-4)


def test_no_crossing_when_the_feet_do_not_pass():
    assert not crossing_exists(0.2, -0.1)
    assert not crossing_exists(0.0, 0.2)
    with pytest.raises(ValueError):
        crossing_phase(0.2, -0.1)
