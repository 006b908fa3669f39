"""Choosing the cases of ``parsph study``: the names and sizes the options give,
checked, and every (problem, knob, value) they ask for with its scene overrides."""
from __future__ import annotations

from parsph.errors import SceneError
from parsph.study.tables import (KNOB_PROBLEMS, PROBLEMS, SIZE_KEY, SIZES, T_COOLING, T_END,
                                 VALUES, Case)


def parse_names(text: str | None, allowed: tuple[str, ...], what: str) -> list[str]:
    """A comma list of names, each checked against ``allowed`` (SceneError: exit 2)."""
    if text is None:
        return list(allowed)
    names = [t.strip() for t in text.split(",") if t.strip()]
    if not names:  # an empty --problems '' is a mistake, not "all of them"
        raise SceneError(f"no {what} named in '{text}': allowed {', '.join(allowed)}")
    for name in names:
        if name not in allowed:
            raise SceneError(f"unknown {what} '{name}': allowed {', '.join(allowed)}")
    return names


def parse_sizes(text: str | None, mode: str, problems: list[str]) -> dict[str, int]:
    """--n: a factor on the particle number ('2', '0.5') or sizes per problem
    ('sod=256,sedov=20'); sedov's lattice side scales as the cube root."""
    sizes = dict(SIZES[mode])
    if not text:
        return sizes
    if "=" not in text:
        try:
            f = float(text)
        except ValueError:
            raise SceneError(f"--n {text!r}: a factor such as 2 or 0.5, or sizes such as "
                             "sod=256,sedov=20") from None
        if not f > 0:
            raise SceneError(f"--n {text!r}: the factor must be positive")
        return {p: max(4, round(n * (f ** (1 / 3) if p == "sedov" else f)))
                for p, n in sizes.items()}
    for item in text.split(","):
        name, _, value = item.partition("=")
        parse_names(name.strip(), PROBLEMS, "problem")
        if not value.strip().isdigit() or int(value) < 4:
            raise SceneError(f"--n {item!r}: the size must be an integer >= 4")
        sizes[name.strip()] = int(value)
    return sizes


def knob_sets(knob: str, value) -> tuple[str, list[str]]:
    """The label and scene overrides of one knob value."""
    if knob == "theta":
        return f"{value:g}", ["gravity.criterion=geometric", f"gravity.theta={value}"]
    if knob == "criterion":
        if value == "geometric":
            return "geometric 0.5", ["gravity.criterion=geometric", "gravity.theta=0.5"]
        return f"relative {value:g}", ["gravity.criterion=relative", f"gravity.alpha={value}"]
    if knob == "quadrupole":
        return ("on" if value else "off"), [f"gravity.quadrupole={str(value).lower()}"]
    if knob == "courant":
        return f"{value:g}", [f"integrator.courant={value}"]
    if knob == "integrator":
        if value == "leapfrog":
            return value, ["integrator.kind=leapfrog"]
        return f"heun {value:g}", ["integrator.kind=heun", f"integrator.tolerance={value}"]
    if knob == "block":
        levels, ratio, contrast = (str(value).split("/") + ["", ""])[:3]
        if levels == "0":
            return "global steps", ["integrator.block_levels=0"]
        return (f"{levels} levels" + (f", ratio {ratio}" if ratio else "") +
                (f", contrast {contrast}" if contrast else ""),
                [f"integrator.block_levels={levels}"] +
                ([f"integrator.block_ratio={ratio}"] if ratio else []) +
                ([f"integrator.block_contrast={contrast}"] if contrast else []))
    if knob == "radiation":
        update, steps = str(value).split("/")
        return (f"{update}, {steps} steps",
                [f"radiation.update={update}", f"integrator.dt_max={T_COOLING / int(steps)!r}"])
    return f"{value}", [f"hydro.{knob}={value}"]


def knob_values(knob: str, problem: str, mode: str) -> list:
    table = VALUES[knob]
    values = table.get(mode, table.get("full", table["quick"])) if mode != "quick" \
        else table["quick"]
    return list(values[problem] if isinstance(values, dict) else values)


def plan(problems: list[str], knobs: list[str], mode: str, sizes: dict[str, int]) -> list[Case]:
    """Every (problem, knob, value) the options ask for, knobs only where they act."""
    cases = []
    for problem in problems:
        base = [f"{SIZE_KEY[problem]}={sizes[problem]}"]
        if problem in T_END[mode]:
            base.append(f"run.t_end={T_END[mode][problem]}")
        if problem != "polytrope":  # the polytrope's drift is read from its snapshots
            base.append("run.snapshots=false")
        else:  # the unrelaxed lattice star: a knob's effect on the drift, without one
            # relaxation per knob value (each would relax its own star)
            base += ["initial.base=lattice", "initial.relax=0"]
        for knob in knobs:
            if problem not in KNOB_PROBLEMS[knob]:
                continue
            for value in knob_values(knob, problem, mode):
                label, sets = knob_sets(knob, value)
                cases.append(Case(problem, knob, label, tuple(base + sets)))
    if not cases:
        pairs = "; ".join(f"{k}: {', '.join(v)}" for k, v in KNOB_PROBLEMS.items())
        raise SceneError(f"no selected knob acts on the selected problems ({pairs})")
    return cases
