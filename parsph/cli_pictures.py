"""The picture commands of ``parsph``: ``plot`` (PNG figures of snapshots and run
folders) and ``movie`` (an animation of a run), with one set of window and
colour-scale options."""
from __future__ import annotations

import argparse
from pathlib import Path

from parsph.errors import ParsphError

IMAGES = ["column", "slice", "temperature", "molecular"]
#: the widest image or movie frame (8,192 pixels across: about 0.5 GB a frame)
MAX_NPIX = 8192


def _window_options(p: argparse.ArgumentParser, npix: int) -> None:
    p.add_argument("--extent", type=float, nargs=4, default=None,
                   metavar=("X0", "X1", "Y0", "Y1"),
                   help="image window in code length (default: around every particle)")
    p.add_argument("--axis", default="z", choices=["x", "y", "z"], help="line of sight")
    p.add_argument("--at", type=float, default=0.0, help="slice position along the axis")
    p.add_argument("--npix", type=int, default=npix, help="pixels across the image")
    p.add_argument("--clim", type=float, nargs=2, default=None, metavar=("LO", "HI"),
                   help="colour scale limits in the colour bar's unit (log10 where it says "
                        "so); default: the range of all panels or frames")


def add_parsers(sub) -> None:
    """The ``plot`` and ``movie`` subcommands."""
    p = sub.add_parser("plot", help="figures from snapshots and run folders (PNG)")
    p.add_argument("what", choices=["energies"] + IMAGES + ["profile"],
                   help="energies: energy history of a run folder; column: column density, "
                        "slice: density slice, temperature and molecular: the gas's "
                        "temperature and fraction of hydrogen in H2, mass-weighted along the "
                        "line of sight (eos.kind = 'h2_he'), profile: profiles against the "
                        "exact solution (of a snapshot)")
    p.add_argument("source", nargs="+", help="a run folder (energies) or a snapshot file; "
                   "the images take several snapshots: one panel each, shared extent "
                   "and colour scale")
    p.add_argument("--out", default=None, help="PNG file (default beside the source)")
    _window_options(p, 400)
    p = sub.add_parser("movie", help="an animation of a run's snapshots (GIF, or MP4 with "
                                     "ffmpeg)")
    p.add_argument("run_dir", help="a run folder (its snap_*.h5 in order are the frames)")
    p.add_argument("--field", default="column", metavar="KIND",
                   help="column (default), slice, temperature, molecular, or any snapshot "
                        "field (e.g. InternalEnergy, Velocities), mass-weighted along the "
                        "line of sight")
    p.add_argument("--out", default=None,
                   help="a .gif or .mp4 file (default RUN_DIR/movie_KIND.gif)")
    p.add_argument("--fps", type=float, default=4.0, help="frames per second")
    p.add_argument("--per-frame-scale", action="store_true",
                   help="each frame its own colour scale (default: one for all frames)")
    _window_options(p, 300)


def pictures(args) -> None:
    """Run ``parsph plot`` or ``parsph movie`` (on one rank: the caller's rank 0)."""
    axis = "xyz".index(args.axis)
    if not 1 <= args.npix <= MAX_NPIX:  # a frame of 10^5 pixels across is 75 GB
        raise ParsphError(f"--npix {args.npix}: from 1 to {MAX_NPIX} pixels across")
    if args.command == "movie":
        from parsph.analysis.movie import make_movie

        out, frames = make_movie(args.run_dir, args.out, args.field, axis, args.at, args.npix,
                                 args.extent, args.clim, args.per_frame_scale, args.fps)
        print(f"wrote {out} ({frames} frames)")
        return
    print(f"wrote {_plot(args, axis)}")


def _plot(args, axis: int) -> Path:
    from parsph.analysis import plots

    srcs = [Path(x) for x in args.source]
    src = srcs[0]
    if len(srcs) > 1 and args.what in ("energies", "profile"):
        raise ParsphError(f"'parsph plot {args.what}' takes one source, not {len(srcs)}")
    if len(srcs) > 1:
        return plots.plot_panels(srcs, args.out or src.with_name(f"panels_{args.what}.png"),
                                 args.what, axis, args.at, args.npix, args.extent, args.clim)
    if args.what == "energies":
        return plots.plot_energies(src, args.out or src / "energies.png")
    if args.what == "profile":
        return plots.plot_profile(src, args.out or src.with_name(f"{src.stem}_profile.png"))
    return plots.plot_image(src, args.out or src.with_name(f"{src.stem}_{args.what}.png"),
                            args.what, axis, args.at, args.npix, args.extent, args.clim)
