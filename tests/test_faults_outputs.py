"""Faults of outputs (issue 20, items 1, 4, 6): progress of an ensemble's workers and of a film off a
terminal, the versions of profiles.csv, the VTK files and a heap's summary, the manifest of the files
beside the heaps of ``dempoly paper``, and ``dempoly heap --vtk --resume``'s series.

Each case ends in the right result or a named error; the counts of cases and outcomes are printed at
the end of the module. Every heap here is h1 at base 4 on the numpy engine (no compile), relaxed for a
few ms: about a second each.
"""

from __future__ import annotations

import collections
import json
import re
import shutil
from pathlib import Path

import numpy as np
import pytest

from dempoly import Simulation, outdir
from dempoly.cli import main
from dempoly.errors import StateFileError
from dempoly.heaps import HeapParams, load, read_profiles_csv
from dempoly.heaps.result import load_record

OUTCOMES: collections.Counter = collections.Counter()


@pytest.fixture(scope="module", autouse=True)
def _report(request):
    yield
    total = sum(OUTCOMES.values())
    lines = [f"fault suite (outputs): {total} cases"]
    lines += [f"  {n:3d}  {what}" for what, n in sorted(OUTCOMES.items())]
    capture = request.config.pluginmanager.getplugin("capturemanager")
    with capture.global_and_fixture_disabled():
        print("\n" + "\n".join(lines))


def _count(kind: str, outcome: str) -> None:
    OUTCOMES[f"{kind}: {outcome}"] += 1


def _heap_args(out: Path, *more: str) -> list[str]:
    """`dempoly heap h1` at base 4 on the numpy engine, relaxed for 3 ms (1000 steps) unless ``more``
    says otherwise (argparse takes the last of a repeated option)."""
    return ["heap", "h1", "--base", "4", "--engine", "numpy", "--max-relax-time", "0.003",
            "--accept-unrelaxed", "--out", str(out), *more]  # fmt: skip


@pytest.fixture(scope="module")
def heap_folder(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("heap") / "h1"
    assert main(_heap_args(out)) == 0
    return out


# -- progress off a terminal --------------------------------------------------------------------------
def test_an_ensembles_worker_prints_progress_lines_naming_its_heap(tmp_path, monkeypatch, capsys):
    """`run_job` (what each worker of ``heap --seeds`` and ``paper`` runs) reports at a steady interval
    on stderr, naming its heap: before, workers built with progress off and a log showed nothing
    between finished heaps."""
    from dempoly.heaps import run_job

    monkeypatch.setenv("DEMPOLY_PROGRESS_INTERVAL", "1e-9")  # a line at every update
    params = HeapParams(kind="h1", base=4, engine="numpy", max_relax_time=0.003)
    run_job(params, str(tmp_path / "job"))
    lines = [line for line in capsys.readouterr().err.splitlines() if line.startswith("dempoly: ")]
    assert lines, "no progress line"
    assert all(line.startswith(f"dempoly: {params.label}: step ") for line in lines), lines[:3]
    assert any("steps/s" in line and "s simulated" in line for line in lines), lines[:3]
    _count("a worker of an ensemble, off a terminal", "progress lines naming its heap")


def test_a_film_reports_progress_off_a_terminal(tmp_path, monkeypatch, capsys):
    pytest.importorskip("imageio")
    from dempoly.film import FrameRecorder, render_film
    from dempoly.testing.scenes import moving_wall_scene

    sim = Simulation(moving_wall_scene(), 2e-6, engine="numpy")
    recorder = FrameRecorder()
    recorder(sim)
    sim.add_observer(recorder, every=20)
    sim.run(steps=60)
    monkeypatch.setenv("DEMPOLY_PROGRESS_INTERVAL", "1e-9")
    render_film(recorder.frames, tmp_path / "a.gif", forces=False)  # progress=None, stderr not a TTY
    lines = [line for line in capsys.readouterr().err.splitlines() if line.startswith("dempoly: film a.gif")]
    assert lines and lines[-1].startswith(f"dempoly: film a.gif: frame {len(recorder.frames)} of "), lines
    assert "frames/s" in lines[-1]
    _count("a film rendered off a terminal", "progress lines")


# -- versions ---------------------------------------------------------------------------------------
def test_profiles_csv_is_versioned_and_read_back(heap_folder, tmp_path):
    path = heap_folder / "profiles.csv"
    columns = read_profiles_csv(path)
    written = json.loads((heap_folder / "profiles.json").read_text())
    want = np.array([np.nan if v is None else v for v in written["S_zz"]], dtype=float)
    assert np.array_equal(columns["S_zz_Pa"], want, equal_nan=True)
    text = path.read_text()
    first, rest = text.split("\n", 1)
    bad = {
        "no version line": rest,
        "version 2": first.replace(" v1 ", " v2 ") + "\n" + rest,
        "a row less": first + "\n" + rest.rsplit("\n", 2)[0] + "\n",
    }
    bad |= {f"truncated to {f:.0%}": text[: int(f * len(text))] for f in (0.0, 0.3, 0.7, 0.99)}
    for what, content in bad.items():
        copy = tmp_path / "profiles.csv"
        copy.write_text(content)
        with pytest.raises(StateFileError, match="profiles.csv"):
            read_profiles_csv(copy)
        _count(f"profiles.csv, {what}", "StateFileError")
    with pytest.raises(StateFileError, match="version '2'"):
        copy.write_text(bad["version 2"])
        read_profiles_csv(copy)


def test_a_heaps_summary_of_another_schema_version_is_refused_by_load(heap_folder, tmp_path):
    folder = tmp_path / "h1"
    shutil.copytree(heap_folder, folder)
    summary = json.loads((folder / "summary.json").read_text())
    assert summary["schema_version"] == 1
    (folder / "summary.json").write_text(json.dumps({**summary, "schema_version": 2}))
    for reader in (load, load_record):
        with pytest.raises(StateFileError, match="schema version 2.*Read it with dempoly"):
            reader(folder)
        _count(f"heaps.{reader.__name__} of a newer summary.json", "StateFileError saying what to do")
    # written before results were versioned (the committed heaps of validation/): the layout of 1
    (folder / "summary.json").write_text(
        json.dumps({k: v for k, v in summary.items() if k != "schema_version"})
    )
    assert load(folder).params.base == 4
    _count("heaps.load of an unversioned summary.json", "read as version 1")


@pytest.fixture(scope="module")
def series(tmp_path_factory) -> Path:
    pytest.importorskip("meshio")
    from dempoly.testing.scenes import moving_wall_scene
    from dempoly.vtk import VTKWriter

    out = tmp_path_factory.mktemp("vtk") / "series"
    sim = Simulation(moving_wall_scene(), 2e-6, engine="numpy")
    sim.add_observer(VTKWriter(out), every=20)
    sim.run(steps=60)
    return out


def test_vtk_files_are_versioned_and_read_back(series, tmp_path):
    from dempoly.vtk import VTU_VERSION, read_frame, read_series

    frames = read_series(series / "particles.pvd")
    assert [name for _, name in frames] == [f"particles_{k:05d}.vtu" for k in range(3)]
    mesh = read_frame(series / "particles_00002.vtu")
    assert int(mesh.field_data["dempoly_vtu_version"][0]) == VTU_VERSION
    vtu = (series / "particles_00002.vtu").read_text()
    pvd = (series / "particles.pvd").read_text()
    bad_vtu = {
        "no version": vtu.replace("dempoly_vtu_version", "other_field"),
        "version 2": vtu.replace('format="ascii">\n1\n', 'format="ascii">\n2\n'),
    }
    bad_vtu |= {f"truncated to {f:.0%}": vtu[: int(f * len(vtu))] for f in (0.0, 0.2, 0.6, 0.99)}
    for what, content in bad_vtu.items():
        assert content != vtu, what
        path = tmp_path / "particles_00000.vtu"
        path.write_text(content)
        with pytest.raises(StateFileError, match="particles_00000.vtu"):
            read_frame(path)
        _count(f".vtu, {what}", "StateFileError")
    bad_pvd = {
        "no version": pvd.replace("<!-- dempoly vtk-series v1 -->\n", ""),
        "version 2": pvd.replace("vtk-series v1", "vtk-series v2"),
        "reversed times": re.sub(r'timestep="[^"]*"', 'timestep="1.0"', pvd, count=1),
    }
    bad_pvd |= {f"truncated to {f:.0%}": pvd[: int(f * len(pvd))] for f in (0.0, 0.5, 0.95)}
    for what, content in bad_pvd.items():
        assert content != pvd, what
        path = tmp_path / "particles.pvd"
        path.write_text(content)
        with pytest.raises(StateFileError, match="particles.pvd"):
            read_series(path)
        _count(f".pvd, {what}", "StateFileError")


def test_a_resumed_series_drops_the_temporary_files_of_a_killed_writer(series, tmp_path):
    """kill -9 in mid-frame leaves a frame's or a series' temporary file; the resumed writer removes
    them (a resumed run's folder was found to differ from an uninterrupted one's by such a file)."""
    from dempoly.vtk import VTKWriter

    folder = tmp_path / "vtk"
    shutil.copytree(series, folder)
    (folder / ".particles_00003.vtu.part").write_text("<VTKFile")
    (folder / ".walls.pvd.x1y2z3.tmp").write_text("<?xml")
    writer = VTKWriter(folder, resume=True)
    assert sorted(p.name for p in folder.iterdir()) == sorted(p.name for p in series.iterdir())
    assert len(writer.frames) == 3
    _count("a series' folder after kill -9 in mid-write", "temporary files removed on resume")


# -- heap --vtk --resume continues the series ---------------------------------------------------------
def _status(argv: list[str]) -> int:
    try:
        return main(argv)
    except SystemExit as stop:  # Ctrl-C of a single heap: SystemExit(130)
        return int(stop.code)


def test_heap_vtk_resume_continues_the_series(tmp_path, monkeypatch, capsys):
    """A build stopped (Ctrl-C) after a checkpoint and two frames later, then resumed, leaves the same
    series, byte for byte, as a build never stopped: the numbering goes on from the checkpoint's time
    and the frames the stopped build wrote after it are written again (before, the resumed series
    started again at particles_00000.vtu and its .pvd lost the frames before the checkpoint)."""
    pytest.importorskip("meshio")
    from dempoly.vtk import VTKWriter

    # two relaxation windows of 1000 steps (a checkpoint at the end of each), a frame every 200 steps
    args = ("--vtk", "200", "--checkpoint-every", "0", "--max-relax-time", "0.0118")
    whole, stopped = tmp_path / "whole", tmp_path / "stopped"
    assert main(_heap_args(whole, *args)) == 0
    index = stopped / ".checkpoint" / "checkpoint.json"
    write, seen = VTKWriter.__call__, {}

    def stop_later(self, sim):  # a Ctrl-C two frames after the first checkpoint
        write(self, sim)
        if index.exists():
            seen.setdefault("at", len(self.frames))
            if len(self.frames) == seen["at"] + 2:
                raise KeyboardInterrupt

    monkeypatch.setattr(VTKWriter, "__call__", stop_later)
    assert _status(_heap_args(stopped, *args)) == 130, "the build ended before the interrupt"
    monkeypatch.setattr(VTKWriter, "__call__", write)
    assert "checkpoint" in capsys.readouterr().err
    assert index.exists()
    assert main(_heap_args(stopped, *args, "--resume")) == 0
    assert "resuming from the checkpoint" in capsys.readouterr().out
    ours = {p.name: p.read_bytes() for p in (stopped / "vtk").iterdir()}
    theirs = {p.name: p.read_bytes() for p in (whole / "vtk").iterdir()}
    assert sorted(ours) == sorted(theirs)
    assert ours == theirs
    _count("heap --vtk stopped after a checkpoint, then --resume", "the series continued, byte-identical")


# -- the files beside the heaps: the manifest of dempoly paper ----------------------------------------
def test_paper_registers_its_page_in_the_manifest_and_resume_verifies_it(tmp_path, monkeypatch, capsys):
    """paper.md, paper.json and the figures beside the heaps' folders are listed in the folder's
    manifest.json: ``--resume`` says when one was changed (and writes it again), refuses a page of other
    heaps (never replacing it), and no other command writes into the folder."""
    from dempoly.heaps import paper, run_jobs

    out = tmp_path / "paper"
    # what a page needs, built first: h1 at μ = 0 and one h2 (of two particles), relaxed briefly
    h1, h2 = (p for p in paper.jobs(base=5, seeds=1) if (p.kind, p.mu) in (("h1", 0.0), ("h2", 0.6)))
    jobs = [h1.replace(max_relax_time=0.005, engine="numpy"),
            h2.replace(max_relax_time=0.005, engine="numpy", max_particles=2)]  # fmt: skip
    assert all(o.ok for o in run_jobs(jobs, out, workers=2, use_dask=False, report=None))
    monkeypatch.setattr(paper, "jobs", lambda **_: jobs)
    argv = ["paper", "--base", "5", "--seeds", "1", "--accept-unrelaxed", "--out", str(out), "--resume"]
    assert main(argv) == 0  # every heap finished: the page is written, nothing built
    top = outdir.read_manifest(out)
    assert top["command"] == "paper"
    assert {"paper.md", "paper.json", "fig2.png", "fig3.png"} <= set(top["files"])
    assert outdir.verify(out, "paper").finished
    _count("dempoly paper's page", "in the folder's manifest")
    capsys.readouterr()
    (out / "paper.md").write_text((out / "paper.md").read_text() + "edited\n")
    assert main(argv) == 0
    said = capsys.readouterr().out
    assert "paper.md is" in said and "the manifest says" in said and "written again" in said, said
    assert outdir.verify(out, "paper").finished and "edited" not in (out / "paper.md").read_text()
    _count("paper --resume, paper.md edited", "said, written again")
    before = {p.name: p.read_bytes() for p in out.iterdir() if p.is_file()}
    assert main([*argv[:4], "2", *argv[5:]]) == 2  # --seeds 2: a page of other heaps
    err = capsys.readouterr().err
    assert "seeds: 1 there, 2 asked" in err and "never replaces" in err, err
    assert {p.name: p.read_bytes() for p in out.iterdir() if p.is_file()} == before
    _count("paper --resume of other heaps on a finished page", "refused, nothing replaced")
    assert main(_heap_args(out)) == 2
    assert "holds the finished result of 'dempoly paper'" in capsys.readouterr().err
    assert {p.name: p.read_bytes() for p in out.iterdir() if p.is_file()} == before
    _count("dempoly heap --out PAPER_FOLDER", "refused, the page untouched")


def test_heap_all_resume_refuses_a_folder_whose_figures_are_of_other_heaps(tmp_path, capsys):
    """The files beside the heaps of ``heap all`` (Fig. 2, Fig. 3, the summary) are in the folder's
    manifest too: ``--resume`` with other heaps is refused before any work, the files untouched."""
    out = tmp_path / "all"
    out.mkdir()
    (out / "fig2.png").write_bytes(b"a figure of base 9")
    outdir.write_manifest(out, [out / "fig2.png"], "heap all", {"base": 9, "seeds": 1, "heaps": []})
    before = {p.name: p.read_bytes() for p in out.iterdir() if p.is_file()}
    argv = ["heap", "all", "--base", "4", "--seeds", "1", "--engine", "numpy", "--resume", "--out", str(out)]
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert "base: 9 there, 4 asked" in err and "never replaces" in err, err
    assert {p.name: p.read_bytes() for p in out.iterdir() if p.is_file()} == before
    assert not [p for p in out.iterdir() if p.is_dir()]  # no heap was started
    _count("heap all --resume of other heaps", "refused before any work, nothing replaced")
