"""Finding and reading scene files: the catalogue shipped in :mod:`parsph.scenes`,
paths on disk, TOML parsing, and :func:`load_scene` from a name to a :class:`Scene`."""
from __future__ import annotations

import tomllib
from importlib import resources
from pathlib import Path

from parsph.errors import SceneError
from parsph.scene.build import build_scene
from parsph.scene.model import Scene
from parsph.scene.overrides import apply_overrides, parse_toml
from parsph.scene.validate import nearest

#: what Windows editors write at the start of a UTF-8 file
BOM = b"\xef\xbb\xbf"


def catalogue() -> dict[str, Path]:
    """Scene files shipped in parsph/scenes, by name."""
    root = resources.files("parsph.scenes")
    return {Path(p.name).stem: Path(str(p)) for p in root.iterdir() if p.name.endswith(".toml")}


def read_text(path: Path) -> str:
    """The text of a scene file, UTF-8 with or without a byte-order mark (anything else,
    or a file that cannot be read: SceneError)."""
    try:
        data = path.read_bytes()
    except OSError as exc:
        raise SceneError(f"cannot read scene '{path}': {exc.strerror}") from None
    skip = len(BOM) if data.startswith(BOM) else 0
    try:
        return data[skip:].decode("utf-8")
    except UnicodeDecodeError as exc:
        raise SceneError(f"{path}: not a UTF-8 text file (byte 0x{data[skip + exc.start]:02x} "
                         f"at offset {skip + exc.start})") from None


def scene_description(path: Path) -> str:
    """First comment line of a scene file."""
    for line in read_text(path).splitlines():
        if line.startswith("#"):
            return line.lstrip("# ").strip()
    return ""


def resolve(name_or_path: str) -> Path:
    """The file of a catalogue name or a path; a one-line error for anything else."""
    cat = catalogue()
    if name_or_path in cat:
        return cat[name_or_path]
    p = Path(name_or_path)
    if p.suffix == ".toml" or p.exists():
        if not p.exists():
            raise SceneError(f"scene file '{p}' does not exist")
        return p
    raise SceneError(f"'{name_or_path}' is neither a scene file nor a catalogue scene: "
                     f"{nearest(name_or_path, cat)}")


def read_toml(path: Path) -> dict:
    """The parsed TOML document of a scene file (bad TOML or a missing file: SceneError)."""
    try:
        return parse_toml(read_text(path), str(path))
    except tomllib.TOMLDecodeError as exc:
        hint = ("; a run's scene.json is read by parsph.load(FOLDER).scene, and "
                "'parsph run --restart' continues a run" if path.suffix == ".json" else "")
        raise SceneError(f"{path}: invalid TOML: {exc}{hint}") from None


def load_scene(name_or_path: str | None, sets: list[str] | None = None) -> Scene:
    """Load a catalogue scene or TOML file, apply overrides, validate."""
    path = resolve(name_or_path or "default")
    return build_scene(apply_overrides(read_toml(path), sets or []))
