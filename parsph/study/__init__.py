"""``parsph study``: what accuracy costs in time.

Each case is one reference problem run with one accuracy knob changed from the
scene's default. It yields one or more errors (against an exact solution or a
conservation law) and two costs: wall seconds per particle update (one
particle through one accepted step, numba compilation excluded by an untimed
warm-up run of the same case) and wall seconds per particle for the whole run
(what a smaller Courant factor really costs: more steps, not dearer ones).
The results go to study.csv, study.md and one Pareto plot per error measure.

This package only gathers the study, one job a module: :mod:`.tables` (problems,
knobs, sizes, values), :mod:`.plan` (the cases the options ask for),
:mod:`.case` (running one case), :mod:`.measures` (its errors), :mod:`.run`
(the whole study), :mod:`.report` (csv, markdown, plots); ``python -m
parsph.study`` (:mod:`.__main__`) runs one case under mpirun.
"""
from parsph.study.case import case_or_failure, case_result, run_case
from parsph.study.measures import MEASURES
from parsph.study.plan import knob_sets, knob_values, parse_names, parse_sizes, plan
from parsph.study.report import (CSV_COLUMNS, long_rows, markdown, problem_table, write_outputs,
                                 write_plots)
from parsph.study.run import command_line, progress_line, run_study, scene_key
from parsph.study.tables import (GRAVITY, HYDRO, KNOB_PROBLEMS, KNOBS, METRIC_TITLES, METRICS,
                                 PROBLEMS, SCENES, SIZE_KEY, SIZES, T_END, VALUES, Case)

__all__ = ["CSV_COLUMNS", "GRAVITY", "HYDRO", "KNOBS", "KNOB_PROBLEMS", "MEASURES", "METRICS",
           "METRIC_TITLES", "PROBLEMS", "SCENES", "SIZES", "SIZE_KEY", "T_END", "VALUES", "Case",
           "case_or_failure", "case_result", "command_line", "knob_sets", "knob_values",
           "long_rows", "markdown", "parse_names", "parse_sizes", "plan", "problem_table",
           "progress_line", "run_case", "run_study", "scene_key", "write_outputs", "write_plots"]
