"""Measures of an encounter's bodies from snapshots: the self-bound set."""
import numpy as np

from parsph.analysis.encounter import self_bound


def test_self_bound_keeps_a_ball_and_drops_the_fast_ones():
    """A uniform ball at rest (mass 1, radius 1, G = 1: escape speed at the
    surface sqrt(2)) is bound; particles given 3x the central escape speed
    sqrt(3) leave it, particles at a tenth of it stay, and a far-off clump
    moving with the ball's speed is not counted as bound to it (its own
    potential is all it has)."""
    rng = np.random.default_rng(4)
    n = 2000
    x = rng.normal(size=(n, 3))
    x *= (rng.random(n) ** (1 / 3) / np.linalg.norm(x, axis=1))[:, None]
    v = np.zeros((n, 3))
    fast, slow = np.arange(0, n, 50), np.arange(25, n, 50)
    v[fast] = 3 * np.sqrt(3.0) * rng.normal(size=(fast.size, 3)) / np.sqrt(3)
    v[fast] *= (3 * np.sqrt(3.0) / np.linalg.norm(v[fast], axis=1))[:, None]
    v[slow] = 0.1 * np.sqrt(3.0) / np.sqrt(3)
    far = np.vstack([x, x[:20] * 0.01 + 50.0])
    vel = np.vstack([v, np.full((20, 3), 2.0)])
    m = np.full(n + 20, 1.0 / n)
    h = np.full(n + 20, 0.05)
    bound = self_bound(far, vel, m, h)
    assert not bound[fast].any()
    assert bound[slow].all()
    rest = np.setdiff1d(np.arange(n), fast)
    assert bound[rest].all()
    assert not bound[n:].any()
    # with the internal energy too: gas hot enough to escape is not bound
    u = np.where(np.arange(n + 20) < 1000, 0.0, 5.0)
    assert not self_bound(far, vel, m, h, u=u)[1000:].any()
