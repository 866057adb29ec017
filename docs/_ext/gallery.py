"""The gallery: each example scene (``examples/*.toml``) with its picture, its film and its file.

``python docs/_ext/gallery.py`` runs every example with ``dempoly run`` and copies its ``final.png`` and
its film (the scene file's ``[output] film``, made by ``dempoly run`` through ``dempoly.figures.film``) into
``docs/_static/gallery/``, where they are committed: a few tens of kB each, and running the three
scenes takes minutes, too long for every build. The documentation build calls ``markdown()``, which
writes the page from the scene files and those media.
"""

from __future__ import annotations

import shutil
import subprocess
import sys
import tempfile
import tomllib
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
MEDIA = ROOT / "docs" / "_static" / "gallery"


def examples() -> list[Path]:
    return sorted((ROOT / "examples").glob("*.toml"))


def _description(path: Path) -> str:
    """The scene file's leading comment, without its command lines."""
    lines = []
    for line in path.read_text().splitlines():
        if not line.startswith("#"):
            break
        text = line[1:].strip()
        if not text.startswith("dempoly "):
            lines.append(text)
    return " ".join(lines)


def film_name(path: Path) -> str | None:
    film = tomllib.loads(path.read_text()).get("output", {}).get("film", "")
    return film or None


def make() -> None:
    """Run every example and copy its picture and film into docs/_static/gallery/."""
    MEDIA.mkdir(parents=True, exist_ok=True)
    for path in examples():
        with tempfile.TemporaryDirectory() as tmp:
            command = [sys.executable, "-m", "dempoly", "run", str(path), "--out", tmp, "--no-vtk"]
            subprocess.run(command, check=True, cwd=ROOT)
            shutil.copy(Path(tmp) / "final.png", MEDIA / f"{path.stem}.png")
            film = film_name(path)
            if film:
                shutil.copy(Path(tmp) / film, MEDIA / f"{path.stem}{Path(film).suffix}")


def markdown() -> str:
    """The gallery page (paths relative to docs/)."""
    lines = [
        "# Gallery",
        "",
        "The example scenes of `examples/`, each with the picture and the film `dempoly run` made of it, "
        "and the scene file itself. Run one with `dempoly run examples/drum.toml` (its outputs go to "
        "`dempoly-out/<name>/`); every key is in the [scene-file reference](scene_reference.md). The "
        "pictures and films were made by `python docs/_ext/gallery.py` and are committed in "
        "`docs/_static/gallery/`; a film is remade from any run's frames with "
        "`dempoly animate dempoly-out/drum -o drum.mp4 --field pressure`.",
        "",
    ]
    for path in examples():
        name = tomllib.loads(path.read_text()).get("name", path.stem)
        lines += [f"## {name[0].upper() + name[1:]}", "", _description(path), ""]
        picture = MEDIA / f"{path.stem}.png"
        film = film_name(path)
        media = f"_static/gallery/{path.stem}{Path(film).suffix}" if film else None
        lines += ["::::{grid} 1 1 2 2", ""]
        if picture.exists():
            lines += [
                ":::{grid-item}",
                f"```{{figure}} _static/gallery/{picture.name}",
                f":alt: {name}: the bodies at the end of the run, coloured by pressure, "
                "with the force network",
                "",
                "At the end of the run: pressure and force network.",
                "```",
                ":::",
            ]
        if media and (ROOT / "docs" / media).exists():
            lines += [":::{grid-item}"]
            if media.endswith(".mp4"):
                lines += [
                    "```{raw} html",
                    f'<video controls loop muted width="100%" src="{media}" aria-label="film of the {name}">'
                    "</video>",
                    "```",
                ]
            else:
                lines += [f"![film of the {name}]({media})"]
            lines += ["", "The film, coloured by the `[output] film_field` of the file.", ":::"]
        lines += ["::::", ""]
        lines += [
            f"`dempoly run examples/{path.name}`",
            "",
            f":::{{dropdown}} The scene file, `examples/{path.name}`",
            f"```{{literalinclude}} ../examples/{path.name}",
            ":language: toml",
            "```",
            ":::",
            "",
        ]
    lines += [
        "## The paper's heaps",
        "",
        "h1 (built on a lattice and relaxed), h2 (poured onto a rough floor) and h3 (poured onto a smooth "
        "wall) at the paper's size, coloured by pressure, with their force networks: the committed output "
        "of `dempoly paper --base 100` (the [capstone page](paper.md) has the stresses and the verdicts).",
        "",
        "```{image} _generated/paper/fig2.png",
        ":alt: the heaps h1, h2 and h3 at base 100, coloured by pressure, with their force networks",
        ":width: 100%",
        "```",
        "",
    ]
    return "\n".join(lines)


if __name__ == "__main__":
    make()
