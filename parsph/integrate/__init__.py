"""Time integrators and time-step criteria."""
from parsph.integrate.block import BlockLeapfrog
from parsph.integrate.heun import Heun
from parsph.integrate.leapfrog import Leapfrog


def make_integrator(scene):
    if scene.integrator.block_levels > 0:
        return BlockLeapfrog(scene)
    return {"leapfrog": Leapfrog, "heun": Heun}[scene.integrator.kind](scene)


__all__ = ["BlockLeapfrog", "Leapfrog", "Heun", "make_integrator"]
