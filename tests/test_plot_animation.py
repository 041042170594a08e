"""Tests for coilpath.plot.animation: GIF frames, size, subsampling, formats; frames given as arrays."""

import matplotlib.animation
import numpy as np
import pytest
from PIL import Image

from coilpath import plot
from coilpath.errors import InputError
from coilpath.formation import Body, Formation

N_BODIES = 10


@pytest.fixture(scope="module")
def formation():
    return Formation([Body(3.41, 0.30, 0.275)] + [Body(2.20, 0.30, 0.275)] * (N_BODIES - 1))


@pytest.fixture(scope="module")
def frames(formation):
    """21 frames of a straight chain sliding along x and turning slowly: (xy (F, H, 2), speed (F, H), t (F,))."""
    t = np.arange(0.0, 21.0, 1.0)
    back = np.concatenate([[0.0], np.cumsum(formation.links)])  # arc distance of each handle behind the lead (m)
    angle = 0.02 * t
    u = np.stack([np.cos(angle), np.sin(angle)], axis=-1)  # (F, 2)
    lead = np.stack([t, np.zeros_like(t)], axis=-1)
    xy = lead[:, None, :] - back[None, :, None] * u[:, None, :]
    speed = 1.0 + 0.01 * np.arange(formation.n_handles)[None, :] + 0.02 * t[:, None]
    return xy, speed, t


def test_animation_gif_frames_and_size(frames, formation, tmp_path):
    xy, speed, t = frames
    calls = []
    path_xy = np.stack([np.linspace(-30.0, 25.0, 100), np.zeros(100)], axis=-1)
    out = plot.write_animation(
        tmp_path / "anim",
        xy[:6],
        speed[:6],
        t[:6],
        formation,
        path_xy=path_xy,
        turn_radius=2.0,
        formats=("gif",),
        progress=lambda i, n: calls.append((i, n)),
    )
    assert out == [tmp_path / "anim.gif"]
    size = out[0].stat().st_size
    assert 0 < size < 500_000
    with Image.open(out[0]) as im:
        assert im.format == "GIF"
        assert im.n_frames == 6
        assert im.size == (400, 400)
        im.seek(0)
        first = np.asarray(im.convert("RGB"))
        im.seek(5)
        last = np.asarray(im.convert("RGB"))
    assert not np.array_equal(first, last)  # the bodies moved
    assert len(calls) == 6


def test_animation_subsamples_and_skips_mp4_without_ffmpeg(frames, formation, tmp_path, monkeypatch):
    xy, speed, t = frames
    monkeypatch.setattr(matplotlib.animation.writers, "is_available", lambda name: False)
    out = plot.write_animation(tmp_path / "a", xy, speed, t, formation, max_frames=4, size=3.0, dpi=50)
    assert out == [tmp_path / "a.gif"]  # mp4 silently skipped
    with Image.open(out[0]) as im:
        assert im.n_frames == 4 and im.size == (150, 150)
    assert plot.write_animation(tmp_path / "b", xy, speed, t, formation, formats=("mp4",)) == []
    assert not (tmp_path / "b.mp4").exists()


def test_animation_rejects_bad_input(frames, formation, tmp_path):
    xy, speed, t = frames
    with pytest.raises(InputError, match="formats"):
        plot.write_animation(tmp_path / "a", xy, speed, t, formation, formats=("avi",))
    with pytest.raises(InputError, match="frames_speed"):
        plot.write_animation(tmp_path / "a", xy, speed[:3], t, formation)
    with pytest.raises(InputError, match="fps"):
        plot.write_animation(tmp_path / "a", xy, speed, t, formation, fps=0)
    with pytest.raises(InputError, match="max_frames"):
        plot.write_animation(tmp_path / "a", xy, speed, t, formation, max_frames=0)
    assert not list(tmp_path.iterdir())
