"""The docs say what the code does."""
from conftest import ROOT
from parsph.docgen import all_scene_keys, scene_reference


def test_scene_reference_is_current():
    text = (ROOT / "docs" / "scene-reference.md").read_text()
    assert text == scene_reference(), "run: parsph reference --out docs/scene-reference.md"


def test_every_scene_key_documented():
    text = scene_reference()
    for key in all_scene_keys():
        table, name = key.split(".")
        assert f"`{name}`" in text, key


def test_readme_opens_with_the_two_commands():
    head = (ROOT / "README.md").read_text().split("\n## ")[0]
    assert "make run" in head and "make test" in head


def test_architecture_names_every_engine_part():
    """docs/architecture.md lists each module of the engine package with its job."""
    text = (ROOT / "docs" / "architecture.md").read_text()
    parts = [p.name for p in (ROOT / "parsph" / "engine").glob("*.py") if p.name != "__init__.py"]
    assert parts and all(f"`{name}`" in text for name in parts), parts
