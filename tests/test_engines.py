"""The fast engines against the reference, bit for bit; the compiled engine's registry, default and cache.

The agreement, shortcut and restart tests of every registered engine live in tests/test_simulation.py;
here: the narrow phases on their own (every overlap field equal to the last bit, on pairs chosen to hit
the unusual paths), the contact law's branches (friction, walls, fixed and locked bodies, the reduced
length, no tension), and what happens without numba.
"""

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from dempoly import ContactParams, InvalidParameterError, Simulation, regular_polygon, suggest_dt
from dempoly.engines import ENGINES, UNAVAILABLE, fastest_engine
from dempoly.overlap import overlap, overlap_batch
from dempoly.testing.polygons import pad, random_pairs, rect
from dempoly.testing.scenes import agitated_scene


def _mixed_pairs():
    """Random convex pairs of 3–24 vertices (apart, touching, crossing, nested), squares sharing edges and
    corners, a polygon with itself, and shallow 12-gon contacts like a heap's, face to face and generic."""
    pairs = random_pairs(seed=31, count=600, reach=2.5)
    unit = rect(0.0, 0.0, 1.0, 1.0) * 1e-3
    pairs += [
        (unit, unit),
        (unit, rect(0.5, 0.0, 1.5, 1.0) * 1e-3),  # collinear edges
        (unit, rect(1.0, 0.0, 2.0, 1.0) * 1e-3),  # touching face to face: no contact
        (unit, unit * 0.25 + 1e-4),  # nested: the centroid-direction normal
        (rect(0.0, 0.4, 3.0, 0.6) * 1e-3, rect(1.4, -1.0, 1.6, 2.0) * 1e-3),  # a cross: no vertex in a box
    ]
    rng = np.random.default_rng(32)
    r = 0.5e-3
    apothem = r * np.cos(np.pi / 12)
    for _ in range(300):
        a = regular_polygon(12, r, rng.uniform(0, np.pi)) + [0.3, -0.7]
        phi = rng.uniform(0, 2 * np.pi)
        d = rng.uniform(0.9, 1.0) * 2 * r
        pairs.append(
            (
                a,
                regular_polygon(12, r, rng.uniform(0, np.pi))
                + a.mean(0)
                + d * np.array([np.cos(phi), np.sin(phi)]),
            )
        )
    for k in range(100):
        a = regular_polygon(12, r, np.pi / 12) + [k * 1e-3, 0.2]
        phi = np.pi / 3 * rng.integers(0, 6)
        d = 2 * apothem * (1 - rng.uniform(0, 1e-4))
        pairs.append((a, a + d * np.array([np.cos(phi), np.sin(phi)])))
    return pairs


def _assert_same_as_reference(batch, pairs):
    hits = 0
    for k, (P, Q) in enumerate(pairs):
        o = overlap(P, Q)
        if o is None:
            assert not batch.hit[k] and batch.area[k] == 0.0, k
            continue
        hits += 1
        assert batch.hit[k], k
        assert batch.area[k] == o.area, k
        assert np.array_equal(batch.centroid[k], o.centroid), k
        assert np.array_equal(batch.normal[k], o.normal, equal_nan=True), k
        assert np.array_equal(batch.chord[k], o.chord), k
    return hits


def test_batch_overlap_is_the_reference_to_the_last_bit():
    pairs = _mixed_pairs()
    P, nP = pad([p for p, _ in pairs])
    Q, nQ = pad([q for _, q in pairs])
    hits = _assert_same_as_reference(overlap_batch(P, nP, Q, nQ), pairs)
    assert 500 < hits < len(pairs)


def test_compiled_overlap_is_the_reference_to_the_last_bit():
    pytest.importorskip("numba")
    from dempoly.engines.compiled import overlap_compiled

    pairs = _mixed_pairs()
    P, nP = pad([p for p, _ in pairs])
    Q, nQ = pad([q for _, q in pairs])
    hits = _assert_same_as_reference(overlap_compiled(P, nP, Q, nQ), pairs)
    assert 500 < hits < len(pairs)


def _branch_scene(params):
    """Walls, a fixed body, rotation-locked bodies, spinning contacts: every branch of the contact law."""
    scene = agitated_scene(n=24, mu=params.mu)
    scene.params = params
    for r in scene.bodies[::3]:
        r.rotation, r.omega = False, 0.0
    b = scene.bodies[4]
    b.fixed, b.mass, b.inertia, b.velocity, b.omega, b.rotation = (
        True,
        np.inf,
        np.inf,
        np.zeros(2),
        0.0,
        False,
    )
    return _tethered(scene)


def _tethered(scene, k=1e3):
    """Tethers on every branch of `dempoly.tether.add_tethers`: x and y, y alone, the angle, and two on one
    body; anchors 1 mm off, so that the springs pull as hard as the contacts push (k = 1e3 N/m: 1 N against
    ~0.04 N of weight)."""
    turning = next(b for b, r in enumerate(scene.bodies) if r.rotation and not r.fixed and b > 5)
    scene.add_tether(1, scene.bodies[1].position + (1e-3, 0.0), k, 0.5, dofs=("x", "y"))
    scene.add_tether(2, scene.bodies[2].position + (0.0, 1e-3), k, 0.0)
    scene.add_tether(turning, scene.bodies[turning].position, k, 1.0, dofs=("y",))
    scene.add_tether(turning, (0.0, 0.0), 1e-5, 1e-8, dofs=("phi",), angle=scene.bodies[turning].angle + 1.0)
    return scene


@pytest.mark.parametrize(
    "params",
    [
        ContactParams(mu=0.4, gamma_n=0.05),
        ContactParams(mu=0.3, length="reduced", tensile=False),
        ContactParams(mu=0.0, gamma_n=0.1, length="reduced"),
    ],
    ids=["friction", "reduced-no-tension", "frictionless-reduced"],
)
@pytest.mark.parametrize("engine", sorted(set(ENGINES) - {"reference"}))
def test_engine_is_the_reference_to_the_last_bit(engine, params):
    runs = {}
    for name in ("reference", engine):
        scene = _branch_scene(params)
        sim = Simulation(scene, suggest_dt(scene), engine=name)
        sim.run(steps=300)
        runs[name] = sim
    ref, fast = runs["reference"], runs[engine]
    assert np.array_equal(fast.state.q, ref.state.q)
    assert np.array_equal(fast.state.qdot, ref.state.qdot)
    assert np.array_equal(fast.state.history.xi, ref.state.history.xi)
    a, b = fast.contacts(), ref.contacts()
    assert len(b["i"]) > 5 and np.any(b["j"] >= 0) and np.any(b["j"] < 0)  # body pairs and wall contacts
    for key in ("i", "j", "area", "point", "normal", "fn", "ft"):
        assert np.array_equal(a[key], b[key]), key


def test_default_engine_is_the_fastest_available():
    expected = "compiled" if "compiled" in ENGINES else "numpy"
    assert fastest_engine() == expected
    assert Simulation(agitated_scene(n=3), 2e-6).engine_name == expected
    assert Simulation(agitated_scene(n=3), 2e-6, engine="numpy").engine_name == "numpy"


def test_an_unavailable_engine_says_why(monkeypatch):
    monkeypatch.setitem(UNAVAILABLE, "gpu-ish", "it needs a library that could not be imported (test)")
    with pytest.raises(InvalidParameterError, match="not available: it needs a library"):
        Simulation(agitated_scene(n=3), 2e-6, engine="gpu-ish")


def test_without_numba_the_other_engines_still_work():
    code = (
        "import sys; sys.modules['numba'] = None\n"
        "import dempoly.engines as e\n"
        "from dempoly import Scene, Simulation, regular_polygon, InvalidParameterError\n"
        "assert 'compiled' not in e.ENGINES and 'numba' in e.UNAVAILABLE['compiled'], e.UNAVAILABLE\n"
        "s = Scene()\n"
        "s.add_body(regular_polygon(6, 1e-3), (0, 0)); s.add_body(regular_polygon(6, 1e-3), (0, 3e-3))\n"
        "sim = Simulation(s, 1e-6); assert sim.engine_name == 'numpy'; sim.run(steps=3)\n"
        "try:\n    Simulation(s, 1e-6, engine='compiled')\n"
        "except InvalidParameterError as err:\n    print('refused:', err)\n"
    )
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    assert "refused: engine 'compiled' is not available: it needs numba" in done.stdout


def test_compiled_cache_is_keyed_on_the_contact_law(tmp_path, monkeypatch):
    pytest.importorskip("numba")
    from numba.core import caching

    import dempoly.engines.compiled as compiled

    # private: numba keeps its cache locators in a private list, and the kernel whose cache key is
    # under test is the compiled module's private _law
    ours = [c for c in caching.CacheImpl._locator_classes if c.__name__.startswith("Dempoly")]
    assert ours, "the dependency-aware cache locators are not installed"
    locator = next(
        loc
        for loc in (c.from_function(compiled._law.py_func, compiled.__file__) for c in ours)
        if loc is not None
    )
    law = tmp_path / "contact.py"
    law.write_text("Y = 1")
    monkeypatch.setattr(compiled, "_DEPENDENCIES", [*compiled._DEPENDENCIES, law])
    before = locator.get_source_stamp()
    law.write_text("Y = 2")
    assert locator.get_source_stamp() != before
    # a function from another file is left to numba's own locators
    assert all(c.from_function(overlap, sys.modules["dempoly.overlap"].__file__) is None for c in ours)


@pytest.mark.skipif("compiled" not in ENGINES, reason="needs numba")
@pytest.mark.parametrize("integrator", ["gear6", "verlet"])
@pytest.mark.parametrize("tethers", [False, True], ids=["", "tethers"])
def test_whole_compiled_steps_are_the_reference_for_any_thread_count(integrator, tethers):
    """Many steps in one compiled call (neighbour-list rebuilds, springs opening and closing, walls,
    tethers) give the reference engine's trajectory to the last bit, with one thread and with two."""
    runs = {}
    for name, threads in (("reference", None), ("compiled", 1), ("compiled", 2)):
        scene = agitated_scene(n=24, mu=0.4)
        scene = _tethered(scene, k=10.0) if tethers else scene  # 0.01 N: the contacts still open and close
        sim = Simulation(scene, suggest_dt(scene), integrator, engine=name, threads=threads)
        sim.run(steps=400)
        runs[name, threads] = sim
    ref = runs["reference", None]
    # springs open at the end: the untethered scene's bound as before the tethers; the tethered scene,
    # held by its springs, keeps 5 at step 400 (what this case needs: several, opening and closing)
    assert ref.neighbour_list.builds >= 2 and len(ref.state.history) > (4 if tethers else 5)
    for key in (("compiled", 1), ("compiled", 2)):
        fast = runs[key]
        assert fast.engine.threads == key[1]
        assert np.array_equal(fast.state.q, ref.state.q), key
        assert np.array_equal(fast.state.qdot, ref.state.qdot), key
        for k in ref.state.extra:
            assert np.array_equal(fast.state.extra[k], ref.state.extra[k]), (key, k)
        assert np.array_equal(fast.state.history.i, ref.state.history.i), key
        assert np.array_equal(fast.state.history.j, ref.state.history.j), key
        assert np.array_equal(fast.state.history.xi, ref.state.history.xi), key
        a, b = fast.contacts(), ref.contacts()
        for field in a.keys():
            assert np.array_equal(a[field], b[field]), (key, field)


@pytest.mark.skipif("compiled" not in ENGINES, reason="needs numba")
def test_threads_are_checked_and_read_from_the_environment(monkeypatch):
    import numba

    scene = agitated_scene(n=4)
    with pytest.raises(InvalidParameterError, match="threads = 0"):
        Simulation(scene, 1e-6, engine="compiled", threads=0)
    with pytest.raises(InvalidParameterError, match="NUMBA_NUM_THREADS"):
        Simulation(scene, 1e-6, engine="compiled", threads=numba.config.NUMBA_NUM_THREADS + 1)
    monkeypatch.setenv("DEMPOLY_THREADS", "1")
    assert Simulation(scene, 1e-6, engine="compiled").engine.threads == 1


@pytest.mark.skipif("compiled" not in ENGINES, reason="needs numba")
def test_a_cold_compile_says_so_first_and_warm_up_caches(tmp_path):
    """In a fresh numba cache the first run prints one line before compiling (off a terminal too);
    `dempoly warm-up` then finds the kernels in the cache."""
    env = {**__import__("os").environ, "NUMBA_CACHE_DIR": str(tmp_path)}
    first = subprocess.run(
        [sys.executable, "-m", "dempoly.cli", "warm-up"], capture_output=True, text=True, timeout=600, env=env
    )
    assert first.returncode == 0, first.stderr
    assert "compiling the compiled engine once" in first.stderr
    assert "compiled into numba's disk cache" in first.stdout
    again = subprocess.run(
        [sys.executable, "-m", "dempoly.cli", "warm-up"], capture_output=True, text=True, timeout=600, env=env
    )
    assert again.returncode == 0, again.stderr
    assert "compiling" not in again.stderr
    assert "loaded from numba's disk cache" in again.stdout


@pytest.mark.skipif("compiled" not in ENGINES, reason="needs numba")
def test_a_process_pool_after_a_parallel_run_works(tmp_path):
    """A parallel compiled run, then dempoly's process pool (as `dempoly heap all` and the validation
    heaps start one): the workers run and give the parent's result (forked workers would be killed by GNU
    OpenMP)."""
    from dempoly.engines.compiled import ensure_compiled

    # The kernels into numba's disk cache first, here (a no-op once this process has them): a script that
    # finds the cache stale compiles them itself, under the time limit below. Measured at load 8: 307 s for
    # the script with a fresh cache (284 s of it the parent's compile; the workers then load the cache in
    # 2.8 s each), 13 s with the kernels cached.
    ensure_compiled()
    code = (
        "from dempoly.heaps import process_pool\n"
        "from dempoly.testing.scenes import agitated_scene\n"
        "from dempoly import Simulation, suggest_dt\n"
        "def job(threads):\n"
        "    s = agitated_scene(n=10)\n"
        "    sim = Simulation(s, suggest_dt(s), engine='compiled', threads=threads)\n"
        "    return sim.run(steps=60).state.q.tobytes().hex()\n"
        "if __name__ == '__main__':\n"
        "    here = job(2)\n"
        "    with process_pool(2) as pool:\n"
        "        there = list(pool.map(job, [1, 2]))\n"
        "    print('same' if there == [here, here] else 'different')\n"
    )
    script = tmp_path / "pool.py"  # a file: the workers import their job from it
    script.write_text(code)
    done = subprocess.run([sys.executable, str(script)], capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    assert done.stdout.strip().endswith("same"), done.stdout + done.stderr


@pytest.mark.skipif("compiled" not in ENGINES, reason="needs numba")
def test_the_default_thread_policy_follows_the_clock(monkeypatch):
    """Below the measured size one thread; above, the faster count by the clock, probing the other."""
    import numba

    from dempoly.engines import threads as t

    monkeypatch.delenv("DEMPOLY_THREADS", raising=False)
    if numba.config.NUMBA_NUM_THREADS < 2:
        pytest.skip("one core")
    most = numba.config.NUMBA_NUM_THREADS
    assert t.ThreadPolicy(2).plan(10, 1000) == (2, 1000)  # explicit: as given, whatever the work
    policy = t.ThreadPolicy()
    assert policy.plan(t.PARALLEL_MIN_CANDIDATES - 1, 1000) == (1, 1000)
    big = t.PARALLEL_MIN_CANDIDATES
    for faster, slower in ((1, most), (most, 1)):
        policy = t.ThreadPolicy(memory={})
        chosen = []
        for _ in range(3 * t.PROBE_EVERY):
            threads, steps = policy.plan(big, 1000)
            policy.record(threads, steps * (1e-3 if threads == faster else 3e-3), steps)
            chosen.append((threads, steps))
        long_calls = [c for c, s in chosen if s == 1000]
        probes = [c for c, s in chosen if s == t.PROBE_STEPS]
        assert set(long_calls) == {faster}
        assert slower in probes and len(probes) <= 4 + 3 * 2  # the first two of each, then one per round
    # the default policies of a process share what they measured: a new engine (add_body) does not probe
    monkeypatch.setattr(t, "_SHARED", {})
    assert t.ThreadPolicy().plan(big - 1, 1000) == (1, 1000)  # below the size: nothing to measure
    first = t.ThreadPolicy()
    for _ in range(6):
        threads, steps = first.plan(big, 1000)
        first.record(threads, steps * (1e-3 if threads == 1 else 3e-3) * big, steps)
    assert t.ThreadPolicy().plan(big, 1000) == (1, 1000)


@pytest.mark.skipif("compiled" not in ENGINES, reason="needs numba")
def test_every_stage_of_a_step_is_written_once():
    """The compiled module's rule: each stage listed in its docstring is one function of another dempoly
    module, compiled from there (in `STAGES`), defined nowhere else — and not in the compiled module."""
    import ast
    import importlib
    import re

    import dempoly
    from dempoly.engines import compiled

    listed = re.findall(r"^- STAGE [^:]+: (dempoly\.[\w.]+)$", compiled.__doc__, flags=re.M)
    assert len(listed) >= 15
    assert listed == [f"{f.__module__}.{f.__name__}" for f in compiled.STAGES]
    package = Path(dempoly.__file__).parent
    defined: dict[str, list[str]] = {}
    for path in package.rglob("*.py"):
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.FunctionDef | ast.Lambda) and hasattr(node, "name"):
                defined.setdefault(node.name, []).append(str(path.relative_to(package)))
    kernel = Path(compiled.__file__).read_text()
    for dotted in listed:
        module, name = dotted.rsplit(".", 1)
        assert getattr(importlib.import_module(module), name) in compiled.STAGES
        assert defined[name] == [module.removeprefix("dempoly.").replace(".", "/") + ".py"], dotted
        short = module.removeprefix("dempoly.").replace("walls", "kinematic_walls")
        assert f"{short}.{name}(" in kernel, f"the compiled module does not call {dotted}"


@pytest.mark.skipif("compiled" not in ENGINES, reason="needs numba")
def test_kinetic_energy_measured_inside_a_compiled_run_is_the_reference_measure():
    """`Simulation.run_measuring`: the compiled run measures inside its run of steps (rebuilds and springs
    along the way) what the reference engine measures in Python after each step, to the last bit."""
    from dempoly.state import mean_kinetic_energies

    scene = agitated_scene(n=24, mu=0.4)
    members = np.arange(24) % 3 != 0
    measured, by_hand = {}, []
    for name, threads in (("reference", None), ("compiled", 1), ("compiled", 2)):
        sim = Simulation(scene, suggest_dt(scene), engine=name, threads=threads)
        sim.run(steps=5)
        measured[name, threads] = sim.run_measuring(300, 16, members)
        if name == "reference":
            ref = Simulation(scene, suggest_dt(scene), engine=name)
            m = ref.model
            inertia = np.where(m.rotation & ~m.fixed, m.inertia, 0.0)

            def look(s, m=m, inertia=inertia):
                by_hand.append(mean_kinetic_energies(m.mass, inertia, s.state.qdot, members))

            ref.run(steps=305, observers=[(look, 16)])
            assert ref.neighbour_list.builds >= 2
    assert measured["reference", None].shape == (19, 2)  # steps 16, 32, …, 304
    assert np.array_equal(measured["reference", None], np.array(by_hand))
    for key, samples in measured.items():
        assert np.array_equal(samples, measured["reference", None]), key
