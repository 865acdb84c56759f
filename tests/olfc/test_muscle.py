import numpy as np

from olfc.sim.muscle import WireLaw


def test_tension_is_zero_when_slack_and_positive_when_stretched():
    """Pull-only: f(x) = 0 for x <= 0, f > 0 for x > 0, increasing."""
    law = WireLaw()
    x = np.linspace(-0.01, 0.02, 301)
    f = law.tension(x)
    assert np.all(f[x <= 0] == 0)
    assert np.all(f[x > 0] > 0)
    assert np.all(np.diff(f[x > 0]) > 0)


def test_elongation_inverts_tension():
    """elongation(tension(x)) = x for x >= 0; the documented values: 100 N at 5.6 mm."""
    law = WireLaw()
    x = np.linspace(0, 0.02, 50)
    np.testing.assert_allclose(law.elongation(law.tension(x)), x, atol=1e-12)
    assert abs(law.elongation(100.0) - 0.0056) < 0.0002
