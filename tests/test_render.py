"""Headless rendering: GIF / MP4 / PNG sheet outputs, colours of a comparison, bad input."""
from __future__ import annotations

import numpy as np
import pytest

from eemc import cli
from eemc.errors import InputError
from eemc.render import RenderConfig, contact_sheet, frame_times, iter_frames, render_motion

SMALL = RenderConfig(width=96, height=72, fps=10.0)


def green_mask(image: np.ndarray) -> np.ndarray:
    """(H, W) pixels of the main character's green (hue test, robust to shading)."""
    r, g, b = (image[..., i].astype(float) for i in range(3))
    return (g > 60) & (g > 1.3 * r) & (g > 1.3 * b)


def orange_mask(image: np.ndarray) -> np.ndarray:
    """(H, W) pixels of the reference character's orange."""
    r, g, b = (image[..., i].astype(float) for i in range(3))
    return (r > 80) & (r > 1.3 * g) & (g > 1.5 * b)


def run_cli(monkeypatch, *argv: str) -> int:
    """``python -m eemc render ...`` in-process, with only the verb under test registered."""
    monkeypatch.setattr(cli, "VERBS", {"render": cli.VERBS["render"]})
    return cli.main(["render", *argv])


def test_frame_times_loop_excludes_end_and_one_shot_ends_on_last_pose(deepmimic_walk):
    looping = frame_times(deepmimic_walk, SMALL, "gif")
    # round(1.266616 s * 10 fps) = 13 frames at 0, 0.1, ..., 1.2 s
    np.testing.assert_allclose(looping, np.arange(13) / 10.0)
    one_shot = frame_times(deepmimic_walk.replace(loop=False), SMALL, "gif")
    np.testing.assert_allclose(one_shot, np.append(np.arange(13) / 10.0, 1.266616))
    sheet = frame_times(deepmimic_walk, RenderConfig(sheet_frames=4, seconds=2.0), "sheet")
    np.testing.assert_allclose(sheet, [0.0, 0.5, 1.0, 1.5])


def test_gif_has_expected_frame_count_and_size(tmp_path, deepmimic_walk):
    import imageio.v3 as iio

    out = tmp_path / "walk.gif"
    report = render_motion(deepmimic_walk, out, SMALL)
    frames = iio.imread(out, index=None)
    assert report.num_frames == 13
    assert frames.shape[:3] == (13, 72, 96)
    assert green_mask(frames[0][..., :3]).sum() > 50


def test_mp4_reads_back(tmp_path, deepmimic_walk):
    import imageio.v2 as imageio

    out = tmp_path / "walk.mp4"
    render_motion(deepmimic_walk, out, SMALL)
    with imageio.get_reader(out, format="FFMPEG") as reader:
        frames = [frame for frame in reader]
    assert len(frames) == 13
    assert frames[0].shape == (72, 96, 3)


def test_png_sheet_has_expected_grid(tmp_path, deepmimic_walk):
    from PIL import Image

    out = tmp_path / "sheet.png"
    config = RenderConfig(width=64, height=48, sheet_frames=5, sheet_columns=3)
    report = render_motion(deepmimic_walk, out, config)
    sheet = np.asarray(Image.open(out).convert("RGB"))
    assert sheet.shape == (2 * 48, 3 * 64, 3)
    assert (report.image_width, report.image_height, report.num_frames) == (192, 96, 5)
    assert np.all(sheet[48:, 128:] == 255)  # the sixth cell is empty


def test_contact_sheet_tiles_row_by_row():
    frames = [np.full((2, 3, 3), value, dtype=np.uint8) for value in (10, 20, 30)]
    sheet = contact_sheet(frames, columns=2)
    assert sheet.shape == (4, 6, 3)
    assert sheet[0, 0, 0] == 10 and sheet[0, 3, 0] == 20 and sheet[2, 0, 0] == 30
    assert np.all(sheet[2:, 3:] == 255)


def test_compare_shows_green_main_left_and_orange_reference_right(deepmimic_walk):
    """Thesis §5.7.2 (Figure 5.10): the main character green on the left, the reference
    orange on the right."""
    config = RenderConfig(width=160, height=120)
    (image,) = iter_frames(deepmimic_walk, np.array([0.0]), config, reference=deepmimic_walk)
    green, orange = green_mask(image), orange_mask(image)
    assert green.sum() > 100 and orange.sum() > 100
    assert np.argwhere(green)[:, 1].mean() < np.argwhere(orange)[:, 1].mean()


def test_single_render_has_no_orange(deepmimic_walk):
    (image,) = iter_frames(deepmimic_walk, np.array([0.3]), RenderConfig(width=160, height=120))
    assert orange_mask(image).sum() == 0
    assert green_mask(image).sum() > 100


def test_camera_follows_the_character(deepmimic_walk):
    """After several cycles the walker (about 1 m/s) is still framed near the picture centre."""
    config = RenderConfig(width=160, height=120)
    first, later = iter_frames(deepmimic_walk, np.array([0.0, 6.0]), config)
    for image in (first, later):
        columns = np.argwhere(green_mask(image))[:, 1]
        assert columns.size > 100
        assert 40 < columns.mean() < 120


def test_wrong_output_suffix_is_one_line_error(tmp_path, deepmimic_walk_path, monkeypatch, capsys):
    out = tmp_path / "walk.avi"
    assert run_cli(monkeypatch, str(deepmimic_walk_path), "-o", str(out)) == 2
    err = capsys.readouterr().err
    assert err.startswith("error: ") and err.count("\n") == 1
    assert str(out) in err and ".avi" in err
    assert not out.exists()


@pytest.mark.parametrize("content",
                         [None, "{not json", '{"Loop": "wrap", "Frames": [[0.1, 0, 0]]}'])
def test_bad_input_file_is_one_line_error_and_writes_nothing(tmp_path, monkeypatch, capsys,
                                                             content):
    source = tmp_path / "motion.json"
    if content is not None:
        source.write_text(content)
    out = tmp_path / "out.gif"
    assert run_cli(monkeypatch, str(source), "-o", str(out)) == 2
    err = capsys.readouterr().err
    assert err.startswith(f"error: {source}: ") and err.count("\n") == 1
    assert sorted(p.name for p in tmp_path.iterdir()) == (["motion.json"] if content else [])


def test_bad_compare_file_is_one_line_error(tmp_path, deepmimic_walk_path, monkeypatch, capsys):
    other = tmp_path / "missing.json"
    out = tmp_path / "out.png"
    assert run_cli(monkeypatch, str(deepmimic_walk_path), "-o", str(out),
                   "--compare", str(other)) == 2
    assert str(other) in capsys.readouterr().err
    assert not out.exists()


def test_odd_mp4_size_and_bad_settings_are_rejected(tmp_path, deepmimic_walk):
    with pytest.raises(InputError, match="even width and height"):
        render_motion(deepmimic_walk, tmp_path / "a.mp4", RenderConfig(width=95, height=72))
    with pytest.raises(InputError, match="fps"):
        render_motion(deepmimic_walk, tmp_path / "a.gif", RenderConfig(fps=0))
    with pytest.raises(InputError, match="frame size"):
        render_motion(deepmimic_walk, tmp_path / "a.gif", RenderConfig(width=8))
    assert list(tmp_path.iterdir()) == []


def test_failure_mid_render_leaves_no_partial_file(tmp_path, deepmimic_walk, monkeypatch):
    import eemc.render as render

    def failing_frames(*args, **kwargs):
        yield np.zeros((72, 96, 3), dtype=np.uint8)
        raise RuntimeError("renderer crashed")

    monkeypatch.setattr(render, "iter_frames", failing_frames)
    for name in ("a.gif", "a.mp4", "a.png"):
        with pytest.raises(RuntimeError):
            render_motion(deepmimic_walk, tmp_path / name, SMALL)
    assert list(tmp_path.iterdir()) == []


def test_cli_render_writes_gif_and_reports(tmp_path, deepmimic_walk_path, monkeypatch, capsys):
    out = tmp_path / "walk.gif"
    code = run_cli(monkeypatch, str(deepmimic_walk_path), "-o", str(out), "--size", "64x48",
                   "--fps", "5", "--compare", str(deepmimic_walk_path))
    assert code == 0
    assert out.exists()
    assert "6 frames of 64x48 px, 1.20 s of animation at 5 fps" in capsys.readouterr().out
    from PIL import Image

    with Image.open(out) as gif:                       # real time: 6 frames x 200 ms
        delays = []
        for index in range(gif.n_frames):
            gif.seek(index)
            delays.append(gif.info["duration"])
    assert sum(delays) == 1200


def test_egl_renderer_draws_the_character_where_available(deepmimic_walk_path, tmp_path):
    """EGL runs in a child process: a broken EGL driver can kill the process that loads it."""
    import subprocess
    import sys

    import imageio.v3 as iio

    from eemc.render import egl_available

    if not egl_available():
        pytest.skip("PyBullet's EGL plugin cannot start on this machine")
    out = tmp_path / "egl.png"
    done = subprocess.run(
        [sys.executable, "-m", "eemc", "render", str(deepmimic_walk_path), "-o", str(out),
         "--compare", str(deepmimic_walk_path), "--renderer", "egl", "--size", "160x120",
         "--frames", "1", "--columns", "1"],
        capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr[-2000:]
    image = iio.imread(out)[..., :3]
    assert image.shape == (120, 160, 3)
    assert green_mask(image).sum() > 100 and orange_mask(image).sum() > 100


def test_unavailable_egl_is_one_clear_error(deepmimic_walk, monkeypatch):
    import eemc.render as render

    monkeypatch.setattr(render, "egl_available", lambda: False)
    with pytest.raises(InputError, match="EGL rendering is not available"):
        iter_frames(deepmimic_walk, np.array([0.0]), RenderConfig(renderer="egl"))


def test_gif_delays_add_up_to_real_time():
    from eemc.render import gif_delays

    delays = gif_delays(30, 30.0)
    assert set(delays) <= {30, 40} and sum(delays) == 1000          # one second, not 0.9 s
    assert sum(gif_delays(15, 15.0)) == 1000 and set(gif_delays(15, 15.0)) == {60, 70}
    assert sum(gif_delays(10, 10.0)) == 1000 and set(gif_delays(10, 10.0)) == {100}
