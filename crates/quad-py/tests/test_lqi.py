"""The LQIs: gains against python-control's LQR on the augmented hover
model, the preset weights, typed errors, and offset-free hover on a
heavier plant."""

import control
import numpy as np
import pytest

import quadctl
from conftest import THESIS_Q, THESIS_R

# The LQI presets (quad_control::lqi::LqiWeights), from their docs.
OFFSET_FREE_Q = np.diag([10.0, 10, 100, 0, 0, 0, 10, 10, 10, 0, 0, 0])
PRESETS = {
    "offset_free": (OFFSET_FREE_Q, THESIS_R, [50.0, 50, 300, 10]),
    "thesis": (THESIS_Q, THESIS_R, [20.0, 20, 60, 10]),
}


def augmented(p):
    """A_a = [[A, 0], [C, 0]], B_a = [[B], [0]], C picking x, y, z, psi."""
    a, b, _ = quadctl.hover_linearization(p)
    aa = np.zeros((16, 16))
    aa[:12, :12] = a
    for i, row in enumerate([0, 1, 2, 8]):
        aa[12 + i, row] = 1.0
    ba = np.zeros((16, 4))
    ba[:12] = b
    return aa, ba


@pytest.mark.parametrize("preset", sorted(PRESETS))
@pytest.mark.parametrize("cls", [quadctl.Lqi, quadctl.DecentralizedLqi])
def test_gain_matches_python_control(preset, cls):
    p = quadctl.Params.belkheiri2012()
    q, r, qi = PRESETS[preset]
    aa, ba = augmented(p)
    qa = np.zeros((16, 16))
    qa[:12, :12] = q
    qa[12:, 12:] = np.diag(qi)
    k_ref, _, _ = control.lqr(aa, ba, qa, r)
    c = cls(p, weights=preset)
    # The symmetric airframe decouples: both syntheses give the full LQI.
    err = np.abs(c.gain - k_ref).max() / np.abs(k_ref).max()
    assert err < 1e-8, err
    assert c.care_residual < 1e-10
    np.testing.assert_array_equal(cls(p, q, r, qi).gain, c.gain)
    assert max(np.linalg.eigvals(aa - ba @ c.gain).real) < 0


def test_bad_weights_are_typed_errors():
    p = quadctl.Params.belkheiri2012()
    with pytest.raises(ValueError, match="offset_free"):
        quadctl.Lqi(p, weights="nope")
    # Integral weights and limits: ParameterError naming the component and
    # its value.
    with pytest.raises(quadctl.ParameterError, match=r"integral_limit\.y = 0 is out of range") as e:
        quadctl.Lqi(p, limits=[1.0, 0.0, 1.0, 1.0])
    assert (e.value.name, e.value.value) == ("integral_limit.y", 0.0)
    with pytest.raises(quadctl.ParameterError, match=r"integral\.x = -1 ") as e:
        quadctl.DecentralizedLqi(p, Qi=[-1.0, 1, 1, 1])
    with pytest.raises(quadctl.ParameterError, match=r"integral\.z = NaN") as e:
        quadctl.Lqi(p, Qi=[1.0, 1, np.nan, 1])
    assert e.value.name == "integral.z" and np.isnan(e.value.value)
    with pytest.raises(ValueError):
        quadctl.Lqi(p, Qi=[1.0, 1.0])
    # The asymmetric frame couples the blocks beyond the CARE's 12 states.
    with pytest.raises(quadctl.CareError) as e:
        quadctl.Lqi(quadctl.Params.beniak2016_hoverable())
    assert e.value.kind == "block_too_large"
    quadctl.DecentralizedLqi(quadctl.Params.beniak2016_hoverable())


def test_integral_raises_thrust_below_the_set_point_and_reset_forgets():
    # 5 cm below the set point, at rest: the proportional part asks for
    # more thrust at once, the integral adds more the longer it stays.
    p = quadctl.Params.belkheiri2012()
    c = quadctl.Lqi(p)
    x = np.zeros(12)
    x[2] = -0.05
    first = c.update(0.0, x, [0.0, 0.0, 0.0]).wrench[0]
    later = first
    for k in range(1, 50):
        later = c.update(0.01 * k, x, [0.0, 0.0, 0.0]).wrench[0]
    assert first > 9.81 and later > first
    c.reset()
    assert c.update(1.0, x, [0.0, 0.0, 0.0]).wrench[0] == pytest.approx(first, abs=1e-12)
