"""The ``parsph`` command: run | prepare | check | info | scenes | bench | study | warmup |
plot | movie | reference."""
from __future__ import annotations

import argparse
import sys
import traceback

from parsph.cli_args import check_writable, count_list, positive_int
from parsph.errors import ParsphError, RankError, output_closed


def _parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(prog="parsph", description="SPH with self-gravity on MPI ranks")
    sub = ap.add_subparsers(dest="command", required=True)

    def scene_args(p, optional=False):
        p.add_argument("scene", nargs="?" if optional else None, default=None,
                       help="catalogue name (see 'parsph scenes') or path to a TOML file")
        p.add_argument("--set", action="append", default=[], metavar="TABLE.KEY=VALUE",
                       help="override a scene key (repeatable); TABLE=off removes a table")

    p = sub.add_parser("run", help="run a scene (default: the built-in default scene)")
    scene_args(p, optional=True)
    p.add_argument("--out", default=None, help="output folder (default runs/<run.name>)")
    p.add_argument("--quiet", action="store_true", help="no step lines or progress bar")
    p.add_argument("--overwrite", action="store_true",
                   help="replace the outputs of an earlier run in the output folder")
    p.add_argument("--restart", default=None, metavar="CHECKPOINT",
                   help="continue from a checkpoint (on any number of ranks); --set may change "
                        "keys such as run.t_end; output goes to the checkpoint's folder unless "
                        "--out")
    p.add_argument("--no-prepare", action="store_true",
                   help="fail with a one-line error instead of making a missing glass or "
                        "relaxed star (e.g. in a time-limited job after 'parsph prepare')")
    p = sub.add_parser("prepare", help="make and store the glasses and relaxed stars a scene "
                                       "starts from (collective on the job's ranks), then exit")
    scene_args(p)
    p = sub.add_parser("check", help="validate a scene and exit")
    scene_args(p)
    p = sub.add_parser("info", help="print the assembled pipeline of a scene")
    scene_args(p, optional=True)
    sub.add_parser("scenes", help="list the scene catalogue")
    p = sub.add_parser("bench", help="time the standard benchmark cases")
    p.add_argument("case", nargs="?", default="hydro_box",
                   help="benchmark case: hydro_box (64,000), sedov (32^3), evrard (51,000), "
                        "plummer (100,000, gravity only), snapshot (writer throughput, 100^3)")
    p.add_argument("--steps", type=positive_int, default=5,
                   help="timed steps (after two warm-up steps)")
    p.add_argument("--n", type=positive_int, default=None,
                   help="lattice points per axis (hydro_box, sedov) or particles (evrard, "
                        "plummer)")
    p.add_argument("--sizes", type=count_list(2), default=None, metavar="LIST",
                   help="cost against N: comma list of particle numbers (e.g. "
                        "1e4,1e5,1e6), one rank each, with power-law and N log N fits")
    p.add_argument("--set", action="append", default=[], metavar="TABLE.KEY=VALUE",
                   help="override a key of the benchmark scene (e.g. gravity.theta=0.7)")
    p.add_argument("--json", default=None, help="also write the result as JSON to this file")
    p.add_argument("--history", default=None, metavar="FILE",
                   help="append the single-case figure (with its machine score and commit) "
                        "to this JSON-lines history, e.g. docs/bench/history.jsonl")
    p.add_argument("--volume", type=count_list(1), default=None, metavar="LIST",
                   help="communication volume per rank at these rank counts (e.g. 2,4,8,16; "
                        "oversubscribed), fitted and projected to 64-1024 ranks and "
                        "10^7-10^9 particles")
    p.add_argument("--weak", type=positive_int, default=None, metavar="N_PER_RANK",
                   help="with --volume: weak scaling, N = N_PER_RANK x ranks particles (on "
                        "hydro_box and sedov the nearest cube)")
    p.add_argument("--volume-compare", default=None, metavar="JSON,JSON,...",
                   help="collectives of stored --volume results at equal rank counts and "
                        "different N: the exponent e of collective bytes ~ N^e")
    p.add_argument("--block", type=positive_int, default=None, metavar="LEVELS",
                   help="block time steps: run the scene CASE (any catalogue scene, e.g. "
                        "capture) to its t_end with global steps and with LEVELS levels")
    p.add_argument("--t-end", type=float, default=None,
                   help="with --block: end time instead of the scene's")
    p.add_argument("--scaling", action="store_true",
                   help="strong scaling from one process: 1 rank, two independent 1-rank runs "
                        "(this machine's ceiling), mpirun -n 2 (bytes per rank: --volume)")
    p = sub.add_parser("study", help="accuracy against time: sweep the accuracy knobs on "
                                     "reference problems (CSV, Markdown, Pareto plots)")
    p.add_argument("--problems", default=None, metavar="LIST",
                   help="comma list of sod, sedov, forces, evrard, polytrope, cooling "
                        "(default all)")
    p.add_argument("--knobs", default=None, metavar="LIST",
                   help="comma list of theta, criterion, quadrupole, n_neigh, kernel, h_method, "
                        "courant, integrator, block, formulation, radiation (default all; "
                        "each acts on some problems only)")
    p.add_argument("--n", default=None, metavar="F|P=N,...",
                   help="a factor on the particle numbers (e.g. 0.5), or sizes per problem "
                        "(e.g. sod=256,sedov=20: left-state particles, lattice side, particles)")
    p.add_argument("--ranks", type=positive_int, default=1,
                   help="run each case under mpirun -n RANKS (default: in this process)")
    mode = p.add_mutually_exclusive_group()
    mode.add_argument("--quick", action="store_true",
                      help="small sizes, three values per knob (a few minutes on 2 cores)")
    mode.add_argument("--full", action="store_true", help="the sizes of the validation tests")
    p.add_argument("--out", default="study", help="output folder (default study/)")
    p = sub.add_parser("warmup", help="compile and cache the numba kernels")
    p.add_argument("--jobs", type=positive_int, default=None,
                   help="compiling processes (default: 2 on a machine with two or more "
                        "cores, 1 under an MPI launcher)")
    from parsph.cli_pictures import add_parsers

    add_parsers(sub)
    p = sub.add_parser("reference", help="print the scene reference (Markdown) from the code")
    p.add_argument("--out", default=None, help="write it to this file instead")
    return ap


def main(argv: list[str] | None = None) -> int:
    args = _parser().parse_args(argv)
    from parsph.parallel.domain import abort_world, world

    comm = world()
    try:
        return _dispatch(args, comm)
    except ParsphError as exc:
        if comm.Get_rank() == 0:
            print(f"parsph: error: {exc}", file=sys.stderr, flush=True)
        return exc.exit_code
    except KeyboardInterrupt:
        if comm.Get_rank() == 0:
            print("parsph: interrupted (no checkpoint written: SIGTERM or SIGUSR1 stop a run "
                  "at one)", file=sys.stderr, flush=True)
        return 130
    except BrokenPipeError:  # `parsph scenes | head`: the reader has gone
        return output_closed()
    except RankError as exc:  # found on this rank alone: one line, then end every rank
        print(f"parsph: error (rank {comm.Get_rank()}): {exc}", file=sys.stderr, flush=True)
        if comm.Get_size() > 1:
            abort_world(exc.exit_code)
        return exc.exit_code
    except Exception:  # a bug or a failure on this rank alone: never leave the others hanging
        traceback.print_exc()
        sys.stderr.flush()
        if comm.Get_size() > 1:
            abort_world(1)
        return 1


def _dispatch(args, comm) -> int:
    from parsph.errors import SceneError
    from parsph.scene import catalogue, load_scene, scene_description

    if getattr(args, "out", None) == "":  # an unset variable in a job script
        raise ParsphError(f"{args.command} --out needs a path (it was given an empty one)")

    if args.command == "scenes":
        if comm.Get_rank() == 0:
            for name, path in sorted(catalogue().items()):
                print(f"{name:<20} {scene_description(path)}")
        return 0
    if args.command in ("plot", "movie"):
        from parsph.cli_pictures import pictures

        if args.out:
            check_writable(args.out)
        if comm.Get_rank() == 0:
            pictures(args)
        return 0
    if args.command == "reference":
        from parsph.docgen import scene_reference

        text = scene_reference()
        if comm.Get_rank() == 0:
            if args.out:
                check_writable(args.out)
                try:
                    with open(args.out, "w") as f:
                        f.write(text)
                except OSError as exc:
                    raise ParsphError(f"cannot write {args.out}: {exc.strerror}") from None
            else:
                print(text)
        return 0
    if args.command == "warmup":
        from parsph.parallel.domain import self_comm
        from parsph.warmup import warmup

        warmup(verbose=comm.Get_rank() == 0, comm=self_comm(), jobs=args.jobs)
        return 0
    if args.command == "study":
        from parsph.study import run_study

        mode = "quick" if args.quick else "full" if args.full else "standard"
        run_study(args.problems, args.knobs, mode, args.n, args.ranks, args.out, comm)
        return 0
    if args.command == "bench":
        from parsph.bench import run_bench, scaling_bench, size_bench, volume_bench

        if args.history and (args.sizes or args.volume_compare or args.volume or args.scaling
                             or args.block is not None or args.case == "snapshot"):
            raise ParsphError("--history keeps the figures of a single-case bench (not of "
                              "--sizes, --volume, --block, --scaling or the snapshot bench)")
        if args.t_end is not None and args.block is None:
            raise ParsphError("--t-end goes with --block LEVELS (the end time of both runs)")
        for path in (args.history, args.json):
            if path:
                check_writable(path)  # before the run, not after it
        if args.sizes:
            size_bench(args.case, args.sizes, args.steps, args.json, comm, args.set)
            return 0
        if args.volume_compare:
            from parsph.bench.volume import compare_volumes

            compare_volumes(args.volume_compare.split(","))
            return 0
        if args.weak is not None and not args.volume:
            raise ParsphError("--weak N_PER_RANK goes with --volume LIST (the rank counts)")
        if args.volume:
            volume_bench(args.case, args.n, args.volume,
                         args.steps, args.json, args.set, weak=args.weak)
            return 0
        if args.block is not None:
            from parsph.bench import block_bench

            block_bench(args.case, args.block, args.t_end, args.json, comm, args.set)
            return 0
        if args.scaling:
            scaling_bench(args.case, n=args.n, steps=args.steps, json_path=args.json,
                          sets=args.set)
            return 0
        result = run_bench(args.case, n=args.n, steps=args.steps, json_path=args.json,
                           comm=comm, sets=args.set)
        if args.history and comm.Get_rank() == 0:
            from parsph.bench.history import append

            append(args.history, [result])
            print(f"  appended to the history {args.history}")
        return 0
    if args.command == "run" and args.restart is not None and not args.restart.strip():
        raise ParsphError("--restart needs the path of a checkpoint (e.g. "
                          "runs/NAME/checkpoint_00000012.h5)")
    if args.command == "run" and args.restart:
        from parsph.engine import Simulation

        if args.scene:
            raise SceneError("give either a scene or --restart CHECKPOINT, not both")
        sim = Simulation.from_checkpoint(args.restart, comm=comm, out_dir=args.out,
                                         sets=args.set, quiet=args.quiet)
        rp = sim.scene.run
        if not sim.more_steps():
            raise ParsphError(f"the checkpoint is at step {sim.step_count}, t = {sim.t:.6g}: "
                              f"run.t_end = {rp.t_end:.6g} and run.max_steps = {rp.max_steps} "
                              "leave no step to run (raise them with --set)")
        sim.run()
        return 0
    scene = load_scene(args.scene, args.set)
    if args.command == "check":
        if comm.Get_rank() == 0:
            print(f"{args.scene}: ok ({scene.run.name}, initial '{scene.initial_kind}')")
        return 0
    from parsph.engine import Simulation
    from parsph.prepare import prepare, run_scene

    if args.command == "prepare":
        prepare(scene, comm)
        if comm.Get_rank() == 0:
            print(f"{args.scene}: prepared ({_prepared_summary(scene)})")
        return 0
    if args.command == "info":
        prepare(scene, comm)
        sim = Simulation(scene, comm=comm, quiet=True)
        if comm.Get_rank() == 0:
            print(format_pipeline(sim))
        return 0
    run_scene(scene, comm, prepare_inputs=not args.no_prepare, out_dir=args.out,
              quiet=args.quiet, overwrite=args.overwrite)
    return 0


def _prepared_summary(scene) -> str:
    from parsph.ics import requirements

    found = requirements(scene)
    return "; ".join(f"{r.describe()} in {r.path}" for r in found) or "it needs no stored input"


def format_pipeline(sim) -> str:
    p = sim.pipeline()
    lines = [f"scene '{sim.scene.run.name}': {sim.store.n} particles, dim {sim.scene.domain.dim}",
             "effects:    " + ", ".join(p["effects"]),
             "integrator: " + p["integrator"],
             "fields:     " + ", ".join(p["fields"]),
             "stages:"]
    for stage, effect, writes in p["stages"]:
        lines.append(f"  {stage:<11} {effect:<28} writes {', '.join(writes) or '-'}")
    lines.append("exchanged per force evaluation (several ranks): "
                 + ("; ".join(p["exchanged"]) or "-"))
    lines.append("snapshot datasets:  " + ", ".join(p["outputs"]))
    return "\n".join(lines)
