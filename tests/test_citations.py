"""Citations point into the repository: every document a comment, docstring or page cites is a file of the
repository, and every section of the design page it cites exists (docs/design.md §8, "Files")."""

from __future__ import annotations

import re
import subprocess
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

# design notes that exist only outside the repository, and must therefore never be cited
FOREIGN = re.compile(r"(?<![\w/.-])(DESIGN|ANALYTIC|STEM|STYLE)\.md\b")
DESIGN_SECTION = re.compile(r"design\.md\s*§\s*(\d+)")
SECTION_LABEL = re.compile(r"^\(design-(\d+)\)=$", re.MULTILINE)


def _tracked_text_files() -> list[Path]:
    names = subprocess.run(
        ["git", "ls-files"], cwd=ROOT, capture_output=True, text=True, check=True
    ).stdout.split()
    suffixes = {".py", ".md", ".toml", ".txt", ".cfg", ".json", ".rst", ".yml", ".yaml"}
    return [ROOT / n for n in names if Path(n).suffix in suffixes and (ROOT / n).is_file()]


def test_no_citation_of_documents_outside_the_repository():
    hits = []
    for path in _tracked_text_files():
        for number, line in enumerate(path.read_text(encoding="utf-8", errors="replace").splitlines(), 1):
            if FOREIGN.search(line):
                hits.append(f"{path.relative_to(ROOT)}:{number}: {line.strip()[:100]}")
    assert not hits, f"{len(hits)} citations of files that are not in the repository:\n" + "\n".join(
        hits[:20]
    )


def test_cited_design_sections_exist():
    design = (ROOT / "docs" / "design.md").read_text(encoding="utf-8")
    sections = {int(s) for s in SECTION_LABEL.findall(design)}
    assert sections >= set(range(1, 10)), (
        f"docs/design.md lacks sections: {sorted(set(range(1, 10)) - sections)}"
    )
    missing = []
    for path in _tracked_text_files():
        text = path.read_text(encoding="utf-8", errors="replace")
        for match in DESIGN_SECTION.finditer(text):
            if int(match.group(1)) not in sections:
                missing.append(f"{path.relative_to(ROOT)}: §{match.group(1)}")
    assert not missing, "citations of sections docs/design.md does not have:\n" + "\n".join(missing)
