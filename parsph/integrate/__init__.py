"""Time integrators and time-step criteria."""
from parsph.integrate.heun import Heun
from parsph.integrate.leapfrog import Leapfrog


def make_integrator(scene):
    return {"leapfrog": Leapfrog, "heun": Heun}[scene.integrator.kind](scene)


__all__ = ["Leapfrog", "Heun", "make_integrator"]
