"""Versioned files (dempoly.io): every failure to read is one StateFileError naming the file; writes
are atomic; a saved simulation reloads bit-identically."""

import io
import json
import os
import zipfile

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from dempoly import ContactParams, Scene, Simulation, regular_polygon
from dempoly.cli import load_heap
from dempoly.errors import StateFileError
from dempoly.heaps import HeapParams
from dempoly.io import (
    SCHEMA_VERSION,
    ArraySpec,
    atomic_save_npz,
    atomic_write_bytes,
    read_json,
    read_npz,
    write_json,
)

DT = 1e-6  # s; below suggest_dt of the scene (1.27e-6 s)


def _scene(friction: bool = True) -> Scene:
    scene = Scene(params=ContactParams(mu=0.5 if friction else 0.0))
    scene.add_wall([(-3e-3, -1e-3), (3e-3, -1e-3), (3e-3, 0.0), (-3e-3, 0.0)])
    scene.add_body(regular_polygon(12, 0.5e-3), (0.0, 0.4995e-3), velocity=(0.05, 0.0))
    scene.add_body(regular_polygon(6, 0.5e-3), (0.999e-3, 0.5e-3), fixed=True)
    scene.add_body(regular_polygon(5, 0.5e-3), (0.0, 1.6e-3), omega=3.0)
    return scene


@pytest.fixture(scope="module")
def saved(tmp_path_factory):
    """A friction scene run 200 steps (springs open) and saved; the file's bytes and members."""
    sim = Simulation(_scene(), DT, engine="numpy")
    sim.run(steps=200)
    assert len(sim.state.history) > 0  # the springs are in the file
    path = tmp_path_factory.mktemp("io") / "state.npz"
    sim.save(path)
    with np.load(path, allow_pickle=False) as z:
        members = {k: z[k] for k in z.files}
    return sim, path, path.read_bytes(), members


def _write_members(path, members):
    buffer = io.BytesIO()
    np.savez(buffer, **members)
    path.write_bytes(buffer.getvalue())
    return path


def _with_header(members, **change):
    header = json.loads(str(members["header"]))
    for k, v in change.items():
        if v is None:
            header.pop(k, None)
        else:
            header[k] = v
    return {**members, "header": np.array(json.dumps(header))}


def _refused(path, *words):
    with pytest.raises(StateFileError) as info:
        Simulation.load(path)
    message = str(info.value)
    assert str(path) in message, message  # names the file
    for w in words:
        assert w in message, message
    return info.value


def test_round_trip_is_bit_identical_and_versioned(saved, tmp_path):
    sim, path, _, members = saved
    header = json.loads(str(members["header"]))
    assert header["format"] == "dempoly-state" and header["schema_version"] == SCHEMA_VERSION
    back = Simulation.load(path, engine="numpy")
    assert np.array_equal(back.state.q, sim.state.q) and np.array_equal(back.state.qdot, sim.state.qdot)
    assert np.array_equal(back.state.history.xi, sim.state.history.xi)
    # the file continued by two engines (copies: the fixture's simulation stays as saved) agrees bit for bit
    straight = Simulation.load(path, engine="reference")
    straight.run(steps=50)
    back.run(steps=50)
    assert np.array_equal(back.state.q, straight.state.q) and np.array_equal(
        back.state.qdot, straight.state.qdot
    )
    # reading back the file written by the continued run works too
    back.save(tmp_path / "again.npz")
    assert np.array_equal(Simulation.load(tmp_path / "again.npz").state.q, back.state.q)


# -- the file is not a dempoly file at all ------------------------------------------------------------
def test_random_bytes(tmp_path):
    path = tmp_path / "junk.npz"
    path.write_bytes(np.random.default_rng(0).bytes(4000))
    _refused(path, "not a zip")


def test_empty_file(tmp_path):
    path = tmp_path / "empty.npz"
    path.write_bytes(b"")
    _refused(path, "empty")


def test_npy_file(tmp_path):
    path = tmp_path / "array.npz"
    np.save(path.open("wb"), np.zeros(3))
    _refused(path, ".npy")


def test_missing_file_and_folder(tmp_path):
    _refused(tmp_path / "nothing.npz", "no such file")
    _refused(tmp_path, "folder")


def test_zip_without_header(tmp_path):
    path = tmp_path / "plain.npz"
    np.savez(path, q=np.zeros((1, 3)))
    _refused(path, "no 'header'")


def test_other_zip(tmp_path):
    path = tmp_path / "other.npz"
    with zipfile.ZipFile(path, "w") as z:
        z.writestr("readme.txt", "hello")
    _refused(path)


def test_pickled_member(tmp_path):
    path = tmp_path / "pickle.npz"
    np.savez(path, header=np.array("{}"), q=np.array([{"a": 1}], dtype=object))
    _refused(path, "pickled")


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(data=st.binary(max_size=600))
def test_any_bytes_are_refused_by_name(tmp_path, data):
    path = tmp_path / "any.npz"
    path.write_bytes(data)
    _refused(path)


@settings(max_examples=30, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(fraction=st.floats(0.0, 0.999))
def test_truncated_file(saved, tmp_path, fraction):
    _, _, data, _ = saved
    path = tmp_path / "cut.npz"
    path.write_bytes(data[: int(fraction * len(data))])
    _refused(path)


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(position=st.integers(0, 10**9), bit=st.integers(0, 7))
def test_flipped_bit_is_found_or_harmless(saved, tmp_path, position, bit):
    """A flipped bit in the data fails the zip's CRC-32; in the header, the JSON or version checks. Only
    bits the zip format never reads back (a timestamp, say) may pass — and then the state is unchanged."""
    sim, _, data, _ = saved
    k = position % len(data)
    damaged = bytearray(data)
    damaged[k] ^= 1 << bit
    path = tmp_path / "flip.npz"
    path.write_bytes(bytes(damaged))
    try:
        back = Simulation.load(path, engine="numpy")
    except StateFileError as e:
        assert str(path) in str(e)
        return
    assert np.array_equal(back.state.q, sim.state.q) and np.array_equal(back.state.qdot, sim.state.qdot)
    assert np.array_equal(back.state.history.xi, sim.state.history.xi) and back.dt == sim.dt


# -- a dempoly file with the wrong content -----------------------------------------------------------
MEMBERS = [
    "gravity", "q", "qdot", "history_i", "history_j", "history_xi", "body_counts", "body_vertices",
    "body_constants", "body_flags", "wall_counts", "wall_vertices", "extra_gear_r2_r5",
]  # fmt: skip


@pytest.mark.parametrize("name", MEMBERS)
def test_missing_member(saved, tmp_path, name):
    _, _, _, members = saved
    path = _write_members(tmp_path / "missing.npz", {k: v for k, v in members.items() if k != name})
    _refused(path, name)


def test_extra_member(saved, tmp_path):
    path = _write_members(tmp_path / "extra.npz", {**saved[3], "surprise": np.zeros(2)})
    _refused(path, "surprise")


@pytest.mark.parametrize(
    ("name", "value", "words"),
    [
        ("q", lambda q: q[:-1], "shape"),
        ("qdot", lambda q: q[:, :2], "shape"),
        ("q", lambda q: q.astype(np.int64), "dtype"),
        ("q", lambda q: q.astype(str), "dtype"),
        ("q", lambda q: np.where(np.arange(q.size).reshape(q.shape) == 4, np.nan, q), "non-finite"),
        ("qdot", lambda q: np.full_like(q, np.inf), "non-finite"),
        ("history_xi", lambda x: x * np.nan, "non-finite"),
        ("history_i", lambda i: i[:-1], "shape"),
        ("body_flags", lambda f: f.astype(float), "dtype"),
        ("extra_gear_r2_r5", lambda e: e[:2], "shape"),
        ("body_counts", lambda c: c + 1, "body_counts"),
        ("body_vertices", lambda v: v[::-1].copy(), "polygon"),
        ("body_constants", lambda c: c * np.array([-1.0, 1.0, 1.0, 1.0]), "mass"),
        ("history_i", lambda i: i + 100, "springs"),
        ("wall_vertices", lambda w: w * np.array([1.0, 0.0]), "wall 0"),
    ],
)
def test_bad_member(saved, tmp_path, name, value, words):
    _, _, _, members = saved
    path = _write_members(tmp_path / "bad.npz", {**members, name: value(members[name])})
    _refused(path, words)


def test_fixed_body_with_velocity(saved, tmp_path):
    _, _, _, members = saved
    qdot = members["qdot"].copy()
    qdot[1, 1] = 0.09  # body 1 is fixed: a phantom velocity would be felt by its neighbours
    path = _write_members(tmp_path / "phantom.npz", {**members, "qdot": qdot})
    _refused(path, "fixed")


@pytest.mark.parametrize(
    ("change", "words"),
    [
        ({"schema_version": 99}, "schema version 99"),
        ({"schema_version": None}, "no schema_version"),
        ({"format": "dempoly-heap"}, "format"),
        ({"dt": -1.0}, "dt"),
        ({"dt": "fast"}, "dt"),
        ({"step": 2.5}, "step"),
        ({"time": 1.0}, "time"),
        ({"integrator": "euler"}, "integrator"),
        ({"params": {"Y": -1.0}}, "Y"),
        ({"params": [1, 2]}, "params"),
        ({"engine": "gpu"}, "gpu"),
        ({"energy_reference": ["a", 1]}, "energy_reference"),
        ({"extra": ["verlet_accel"]}, "history"),
        ({"thickness": 0}, "thickness"),
        ({"max_overlap_fraction": 5}, "max_overlap_fraction"),
        ({"neighbours": None}, "neighbours"),
    ],
)
def test_bad_header(saved, tmp_path, change, words):
    path = _write_members(tmp_path / "header.npz", _with_header(saved[3], **change))
    _refused(path, words)


def test_other_version_names_both(saved, tmp_path):
    path = _write_members(
        tmp_path / "v2.npz", _with_header(saved[3], schema_version=2, dempoly_version="9.9")
    )
    error = _refused(path, "schema version 2", "9.9", f"reads schema version {SCHEMA_VERSION}")
    assert error.path == str(path)


@pytest.mark.parametrize("text", ["{not json", "[1, 2, 3]", ""])
def test_header_not_a_json_object(saved, tmp_path, text):
    path = _write_members(tmp_path / "json.npz", {**saved[3], "header": np.array(text)})
    _refused(path, "header")


def test_header_not_text(saved, tmp_path):
    path = _write_members(tmp_path / "hdr.npz", {**saved[3], "header": np.zeros(3)})
    _refused(path, "header")


# -- writing -----------------------------------------------------------------------------------------
def test_save_to_missing_folder(tmp_path):
    sim = Simulation(_scene(), DT, engine="numpy")
    with pytest.raises(StateFileError, match="does not exist"):
        sim.save(tmp_path / "no" / "such" / "state.npz")


def test_failed_write_keeps_the_old_file(tmp_path, monkeypatch):
    path = atomic_write_bytes(tmp_path / "f.bin", b"old")

    def full_disk(fd):
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(os, "fsync", full_disk)
    with pytest.raises(StateFileError, match="No space left"):
        atomic_write_bytes(path, b"new")
    assert path.read_bytes() == b"old"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["f.bin"]  # no temporary file left


def test_npz_helpers_for_other_formats(tmp_path):
    """The helpers heap results use: another format, checked members with named sizes."""
    path = atomic_save_npz(tmp_path / "r.npz", {"x": np.arange(3.0), "y": np.ones((3, 2))}, {"a": 1}, "demo")
    spec = {"x": ArraySpec("f", ("N",)), "y": ArraySpec("f", ("N", 2), finite=True)}
    header, arrays = read_npz(path, "demo", spec)
    assert header["a"] == 1 and np.array_equal(arrays["x"], np.arange(3.0))
    with pytest.raises(StateFileError, match="axis 0 should be 3"):
        read_npz(atomic_save_npz(tmp_path / "s.npz", {"x": np.arange(3.0), "y": np.ones((4, 2))}, {}, "demo"),
                 "demo", spec)  # fmt: skip
    with pytest.raises(StateFileError, match="not 'dempoly-state'"):
        Simulation.load(path)


def test_json_helpers(tmp_path):
    write_json(tmp_path / "s.json", {"a": 1}, kind="demo")
    assert read_json(tmp_path / "s.json", required=["a"], kind="demo")["a"] == 1
    with pytest.raises(StateFileError, match="keys"):
        read_json(tmp_path / "s.json", required=["b"])
    with pytest.raises(StateFileError, match="schema version 7"):
        write_json(tmp_path / "t.json", {"schema_version": 7, "format": "demo"})
        read_json(tmp_path / "t.json", kind="demo")
    # JSON has no NaN or infinity: written as null (the one rule of dempoly's JSON files), numpy made plain
    path = write_json(
        tmp_path / "n.json", {"x": float("nan"), "y": (np.inf, np.float32(2.5)), "z": np.arange(2)}
    )
    strict = json.loads(path.read_text(), parse_constant=lambda word: pytest.fail(f"{word} is not JSON"))
    assert strict == {"x": None, "y": [None, 2.5], "z": [0, 1]}


# -- heap folders (`load_heap`) ----------------------------------------------------------------------
@pytest.fixture
def heap_folder(saved, tmp_path):
    folder = tmp_path / "heap"
    folder.mkdir()
    (folder / "state.npz").write_bytes(saved[2])
    summary = {
        "kind": "h1", "parameters": HeapParams(kind="h1").to_dict(), "floor_level_m": 0.0, "relaxation": {},
        "construction": {}, "wall_time_s": 1.0,
    }  # fmt: skip
    (folder / "summary.json").write_text(json.dumps(summary))
    return folder


def _edit_summary(folder, **change):
    summary = json.loads((folder / "summary.json").read_text())
    (folder / "summary.json").write_text(json.dumps({**summary, **change}))


def test_heap_folder_loads(heap_folder):
    assert load_heap(heap_folder).kind == "h1"


@pytest.mark.parametrize(
    ("damage", "words"),
    [
        (lambda f: (f / "summary.json").unlink(), "no such file"),
        (lambda f: (f / "summary.json").write_text("{oops"), "JSON"),
        (lambda f: (f / "summary.json").write_text("[]"), "object"),
        (lambda f: (f / "summary.json").write_text('{"kind": "h1"}'), "missing"),
        (lambda f: _edit_summary(f, parameters={"base": -3}), "parameters are invalid"),
        (lambda f: _edit_summary(f, parameters=[1]), "parameters are invalid"),
        (lambda f: (f / "state.npz").write_bytes(b"PK\x03\x04 truncated"), "state.npz"),
        (lambda f: (f / "state.npz").unlink(), "state.npz"),
    ],
)
def test_damaged_heap_folder(heap_folder, damage, words):
    damage(heap_folder)
    with pytest.raises(StateFileError, match=words):
        load_heap(heap_folder)


def test_missing_heap_folder(tmp_path):
    with pytest.raises(StateFileError, match="no such folder"):
        load_heap(tmp_path / "nothing")
