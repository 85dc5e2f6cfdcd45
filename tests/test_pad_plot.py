"""The PAD plane picture (eemc.pad_plot) and ``classify FILE --plot OUT.png``."""
from __future__ import annotations

import numpy as np
import pytest

from eemc import pad_plot
from eemc.cli import main
from eemc.emotions import PRESETS

WALK = "data/motions/bandai_walk_neutral.json"
SAD = "data/motions/bandai_walk_sad.json"


def test_dominance_colours_run_blue_white_red_with_the_alphas_given():
    colours = pad_plot.dominance_colours([-1.0, 0.0, 1.0, 7.0], alphas=[0.1, 0.2, 0.3, 0.4])
    blue, white, red, clipped = colours
    assert blue[2] > blue[0] and red[0] > red[2]               # -1 blue, +1 red
    assert np.allclose(white[:3], white[0], atol=0.15)         # 0 is (almost) grey-white
    assert np.allclose(clipped[:3], red[:3])                   # outside [-1, 1]: clipped
    assert np.allclose(colours[:, 3], [0.1, 0.2, 0.3, 0.4])


def test_trail_fades_linearly_to_a_floor():
    fade = pad_plot.TRAIL_FADE_SECONDS
    alphas = pad_plot.trail_alphas([0.0, fade / 2, fade, 10 * fade, -5.0])
    assert np.allclose(alphas, [1.0, 0.5, pad_plot.MIN_TRAIL_ALPHA, pad_plot.MIN_TRAIL_ALPHA, 1.0])


def test_plane_artists_take_the_points_given():
    from matplotlib.figure import Figure

    axes = Figure().add_subplot()
    pad_plot.draw_plane(axes)
    artists = pad_plot.add_plane_artists(axes)
    trail = [(0.1, 0.2, 0.3), (-0.4, 0.5, -0.6)]
    pad_plot.set_plane_artists(artists, trail=trail, alphas=[0.5, 1.0], final=(0.7, -0.8, 0.0),
                               target=None, sliders=(0.0, 0.1, 0.2))
    assert np.allclose(artists.trail.get_offsets(), [[0.1, 0.2], [-0.4, 0.5]])
    assert np.allclose(artists.trail.get_facecolor()[:, 3], [0.5, 1.0])
    assert np.allclose(artists.final.get_offsets(), [[0.7, -0.8]])
    assert len(artists.target.get_offsets()) == 0              # no edit: no target shown
    assert np.allclose(artists.sliders.get_offsets(), [[0.0, 0.1]])
    labels = {text.get_text() for text in axes.texts}
    assert labels == set(PRESETS)                               # the ten presets, named


def test_classify_plot_writes_the_timeline_and_the_plane(tmp_path, capsys):
    from PIL import Image

    out = tmp_path / "sad.png"
    assert main(["classify", SAD, "--plot", str(out)]) == 0
    assert "final" in capsys.readouterr().out                  # the text report as before
    image = np.asarray(Image.open(out).convert("RGB"), dtype=float)
    assert image.shape == (440, 1000, 3)
    left, right = image[:, :520], image[:, 520:]
    assert left.std() > 10 and right.std() > 10                # both panels drawn
    assert not list(tmp_path.glob(".*"))                       # no temporary left


@pytest.mark.parametrize("arguments, message", [
    ([WALK, SAD, "--plot", "{tmp}/two.png"], "--plot draws one FILE, not 2"),
    ([WALK, "--plot", "{tmp}/plot.gif"], "--plot must end in .png or .svg or .pdf"),
    ([WALK, "--plot", "{tmp}/missing/plot.png"], "does not exist"),
])
def test_classify_plot_refuses_before_any_work(tmp_path, capsys, arguments, message):
    arguments = [a.format(tmp=tmp_path) for a in arguments]
    assert main(["classify", *arguments]) == 2
    captured = capsys.readouterr()
    assert message in captured.err and captured.out == ""
    assert not any(tmp_path.iterdir())
