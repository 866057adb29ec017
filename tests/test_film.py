"""Films (dempoly.film): frames recorded, saved, loaded and rendered to an mp4 and a GIF that read back."""

import numpy as np
import pytest

from dempoly import InvalidParameterError, Simulation
from dempoly.film import FrameRecorder, load_frames, render_film
from dempoly.testing.scenes import moving_wall_scene

iio = pytest.importorskip("imageio.v3")


@pytest.fixture(scope="module")
def frames(tmp_path_factory):
    sim = Simulation(moving_wall_scene(), 2e-6, engine="numpy")
    recorder = FrameRecorder()
    recorder(sim)
    sim.add_observer(recorder, every=50)
    sim.run(steps=150)
    path = recorder.save(tmp_path_factory.mktemp("film") / "frames.npz")
    loaded = load_frames(path)
    assert len(loaded) == 4
    assert loaded.times == pytest.approx([0.0, 1e-4, 2e-4, 3e-4], rel=1e-12, abs=1e-18)
    assert np.array_equal(loaded.q[-1], sim.state.q)
    assert np.array_equal(loaded.walls[-1][3], sim.wall_vertices()[3])  # the paddle where it is now
    return loaded


@pytest.mark.parametrize("suffix", ["mp4", "gif"])
def test_a_film_reads_back_with_one_image_per_frame(frames, tmp_path, suffix):
    path = render_film(frames, tmp_path / f"film.{suffix}", field="speed", progress=False)
    images = iio.imread(path, index=None) if suffix == "gif" else np.stack(list(iio.imiter(path)))
    assert images.shape[0] == len(frames)
    assert images.shape[1:3] == (720, 960)
    # frames differ (the bodies move) and are not blank
    assert images[0].std() > 10
    assert np.abs(images[-1].astype(int) - images[0].astype(int)).mean() > 0.1


def test_a_film_refuses_what_it_cannot_do(frames, tmp_path):
    with pytest.raises(InvalidParameterError, match="must end in one of"):
        render_film(frames, tmp_path / "film.avi")
    with pytest.raises(InvalidParameterError, match="choose one of"):
        render_film(frames, tmp_path / "film.gif", field="temperature")
    with pytest.raises(InvalidParameterError, match="no such frames file"):
        load_frames(tmp_path / "missing.npz")
