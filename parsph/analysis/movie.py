"""``parsph movie``: an animation of a run's snapshots, one frame each, on one
window and (by default) one colour scale, as GIF (matplotlib's Pillow writer,
always there) or MP4 (needs ffmpeg)."""
from __future__ import annotations

from pathlib import Path

from parsph.analysis import images
from parsph.errors import ParsphError

#: file suffix -> matplotlib writer
WRITERS = {".gif": "pillow", ".mp4": "ffmpeg"}


def movie_writer(out: Path, fps: float):
    """The matplotlib writer for ``out``'s suffix; a one-line error if it cannot be."""
    from matplotlib import animation

    name = WRITERS.get(out.suffix.lower())
    if name is None:
        raise ParsphError(f"'{out}': a movie is .gif or .mp4, not '{out.suffix or 'no suffix'}'")
    if not animation.writers.is_available(name):
        raise ParsphError(f"writing MP4 needs ffmpeg, which is not on the PATH: install it "
                          f"(e.g. apt-get install ffmpeg) or write a GIF (--out "
                          f"{out.with_suffix('.gif')})")
    return animation.writers[name](fps=fps)


def make_movie(run_dir: str | Path, out: str | Path | None = None, kind: str = "column",
               axis: int = 2, at: float = 0.0, npix: int = 300, extent=None, clim=None,
               per_frame: bool = False, fps: float = 4.0) -> tuple[Path, int]:
    """Animate ``kind`` (as ``parsph plot``: column, slice, temperature, molecular,
    or a field's mass-weighted mean) over the snapshots of a run folder; returns
    (file, frames). The colour scale is that of all frames together unless
    ``per_frame`` (or given as ``clim``)."""
    from tqdm import tqdm

    from parsph.api.folder import RunFolder

    if not fps > 0:
        raise ParsphError(f"--fps {fps:g}: expected a positive number of frames per second")
    folder = RunFolder(run_dir)
    if not len(folder):
        raise ParsphError(f"no snapshots (snap_*.h5) in '{run_dir}': nothing to animate")
    out = Path(out) if out is not None else folder.path / f"movie_{kind}.gif"
    writer = movie_writer(out, fps)
    snaps = folder.snapshots
    extent = images.window(snaps, axis, extent)
    pics = [images.picture(s, kind, axis, at, npix, extent)
            for s in tqdm(snaps, desc="rendering", unit="frame", disable=None)]
    if per_frame:
        frames = [(shown[0], lo, hi) for shown, lo, hi, _ in
                  (images.colour_scale([p], clim) for p in pics)]
    else:
        shown, lo, hi, _ = images.colour_scale(pics, clim)
        frames = [(img, lo, hi) for img in shown]
    _write(out, writer, snaps, pics, frames)
    return out, len(pics)


def _write(out: Path, writer, snaps, pics, frames) -> None:
    """Draw the first frame, then update its image, limits and title frame by frame."""
    from matplotlib import animation
    from tqdm import tqdm

    plt = images.figure()
    fig, ax = plt.subplots(figsize=(5.6, 4.6))
    img, lo, hi = frames[0]
    im = images.draw(ax, img, pics[0].extent, lo, hi, images.CMAPS[pics[0].scale])
    images.label_axes(ax, snaps[0], pics[0].axis)
    fig.colorbar(im, ax=ax, label=pics[0].label, shrink=0.9)
    name = (snaps[0].source or {}).get("run", {}).get("name", "")
    title = ax.set_title("")

    def frame(i: int):
        im.set_data(frames[i][0])
        im.set_clim(frames[i][1], frames[i][2])
        title.set_text(f"{name}  {images.time_label(snaps[i])}")
        return im, title

    anim = animation.FuncAnimation(fig, frame, frames=len(frames), blit=False)
    try:
        out.parent.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        plt.close(fig)
        raise ParsphError(f"cannot write '{out}': {exc.strerror or exc}") from None
    with tqdm(total=len(frames), desc="writing", unit="frame", disable=None) as bar:
        try:
            anim.save(out, writer=writer, progress_callback=lambda i, n: bar.update(1))
        except OSError as exc:
            raise ParsphError(f"cannot write '{out}': {exc.strerror or exc}") from None
        finally:
            plt.close(fig)
