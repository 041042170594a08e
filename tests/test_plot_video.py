"""Tests for coilpath.plot.video: MP4 through imageio-ffmpeg, the frames chosen, what a frame shows, GIF fallback."""

import gc
from types import SimpleNamespace

import numpy as np
import pytest
from PIL import Image

from coilpath.errors import InputError
from coilpath.formation import Body, Formation
from coilpath.plot import video
from coilpath.plot.video import LiveCurve, SpeedProfile, frame_indices, nice_length, write_video

N_BODIES = 10


@pytest.fixture(scope="module")
def formation():
    return Formation([Body(3.41, 0.30, 0.275)] + [Body(2.20, 0.30, 0.275)] * (N_BODIES - 1))


@pytest.fixture(scope="module")
def frames(formation):
    """21 samples of a straight chain sliding along x and turning slowly (xy, speed, t as a ChainState has them)."""
    t = np.arange(0.0, 21.0, 1.0)
    back = np.concatenate([[0.0], np.cumsum(formation.links)])  # arc distance of each handle behind the lead (m)
    angle = 0.02 * t
    u = np.stack([np.cos(angle), np.sin(angle)], axis=-1)
    lead = np.stack([t, np.zeros_like(t)], axis=-1)
    xy = lead[:, None, :] - back[None, :, None] * u[:, None, :]
    speed = 1.0 + 0.01 * np.arange(formation.n_handles)[None, :] + 0.02 * t[:, None]
    return SimpleNamespace(xy=xy, speed=speed, t=t)


def read_mp4(path):
    """Every frame of an MP4 as imageio reads it, ``(F, height, width, 3)`` uint8."""
    import imageio.v3 as iio

    out = iio.imread(path, plugin="FFMPEG", index=None)
    gc.collect()  # imageio's reader leaves a pipe to ffmpeg to the collector: close it inside this test
    return out


# imageio's ffmpeg reader (imageio 2.38) leaves its pipes to an exited ffmpeg unclosed: not ours to fix.
@pytest.mark.filterwarnings("ignore::pytest.PytestUnraisableExceptionWarning")
def test_an_mp4_with_the_frames_chosen_and_live_panels(frames, formation, tmp_path):
    assert video.ffmpeg_available()  # imageio-ffmpeg ships its own ffmpeg: no system one needed
    panels = [SpeedProfile(frames.speed, level=1.5), LiveCurve(frames.speed.max(axis=1), "max speed (m/s)", 1.5)]
    out = write_video(tmp_path / "v", frames, formation, "slide", panels=panels, n_frames=8, fps=10)
    assert out == tmp_path / "v.mp4"
    px = read_mp4(out)
    assert px.shape == (8, 640, 640 + 448, 3)  # 8 of the 21 samples, plan view and panels
    # The formation moves and the live curve grows: the first and last frames differ on both sides.
    plan, side = slice(0, 640), slice(640, None)
    assert np.abs(px[0, :, plan].astype(int) - px[-1, :, plan]).mean() > 1.0
    assert np.abs(px[0, :, side].astype(int) - px[-1, :, side]).mean() > 0.1
    # Fewer samples than frames asked: every sample once.
    assert read_mp4(write_video(tmp_path / "w", frames, formation, "few", n_frames=100)).shape[0] == 21


def test_frame_indices_and_scale_bar_length():
    idx = frame_indices(301, 150)
    assert idx.size == 150 and idx[0] == 0 and idx[-1] == 300 and np.all(np.diff(idx) >= 1)
    assert frame_indices(7, 150).tolist() == list(range(7))
    for span in (0.07, 0.9, 7.3, 24.0, 381.0):
        bar = nice_length(span)
        mantissa = bar / 10 ** np.floor(np.log10(bar))
        assert round(mantissa, 9) in (1.0, 2.0, 5.0) and span / 7.5 <= bar <= span / 3, span


def test_a_gif_when_imageio_ffmpeg_cannot_run(frames, formation, tmp_path, monkeypatch):
    monkeypatch.setattr(video, "ffmpeg_available", lambda: False)
    monkeypatch.setattr(video, "GIF_MAX_FRAMES", 5)
    out = write_video(tmp_path / "v", frames, formation, "fallback", n_frames=12)
    assert out == tmp_path / "v.gif" and not (tmp_path / "v.mp4").exists()
    with Image.open(out) as im:
        assert im.format == "GIF" and im.n_frames == 5 and im.size == (320, 320)  # halved, at most GIF_MAX_FRAMES
        im.seek(0)
        first = np.asarray(im.convert("RGB"))
        im.seek(4)
        assert not np.array_equal(first, np.asarray(im.convert("RGB")))


def test_bad_input_is_refused_naming_the_field(frames, formation, tmp_path):
    with pytest.raises(InputError, match="frames"):
        write_video(tmp_path / "a", frames.xy, formation, "t")
    short = SimpleNamespace(xy=frames.xy, speed=frames.speed[:3], t=frames.t)
    with pytest.raises(InputError, match=r"frames\.speed"):
        write_video(tmp_path / "a", short, formation, "t")
    with pytest.raises(InputError, match="fps"):
        write_video(tmp_path / "a", frames, formation, "t", fps=0)
    with pytest.raises(InputError, match="n_frames"):
        write_video(tmp_path / "a", frames, formation, "t", n_frames=0)
    with pytest.raises(InputError, match=r"panels\[0\]"):
        write_video(tmp_path / "a", frames, formation, "t", panels=[LiveCurve(np.zeros(3), "y")])
    assert not list(tmp_path.iterdir())  # nothing written


def test_an_ffmpeg_that_fails_is_a_coilpath_error_not_a_traceback(frames, formation, tmp_path, monkeypatch):
    import shutil

    import imageio_ffmpeg

    from coilpath.errors import CoilpathError

    monkeypatch.setattr(imageio_ffmpeg, "get_ffmpeg_exe", lambda: shutil.which("false"))  # exits 1 at once
    with pytest.raises(CoilpathError, match=r"ffmpeg could not write v\.mp4"):
        write_video(tmp_path / "v", frames, formation, "t", n_frames=5)
