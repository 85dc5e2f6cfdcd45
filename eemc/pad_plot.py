"""The PAD plane: the picture of the control window's PAD view and of ``classify --plot``
(thesis §2.6, §5.7.2, Table 5.1).

Pleasure runs across and Arousal up, both in [-1, 1]; Dominance is each point's
colour (:data:`DOMINANCE_COLOURMAP`: blue -1, white 0, red +1, with a colour bar).
On the plane: the ten presets the interface names (:data:`eemc.emotions.PRESETS`)
as labelled points; the readings of the latest batches as a trail that fades with
age (:func:`trail_alphas`); the whole animation's reading (a star); the target of the
edit on the character (a diamond); the sliders' point (a ring: what Confirm would ask).

Nothing here picks a matplotlib backend: the functions draw on the ``Axes`` they are
given.  The window embeds its figure in Tk (``gui.pad_view``, TkAgg, blitting the
changing points over a saved background); :func:`save_classification_plot` writes a
file with matplotlib's ``Figure`` alone (Agg), which needs no display.

Units: PAD in [-1, 1], seconds.
"""
from __future__ import annotations

import os
from typing import NamedTuple

import numpy as np

DOMINANCE_COLOURMAP = "coolwarm"
"""Dominance -1 (blue) ... +1 (red)."""
TRAIL_FADE_SECONDS = 60.0
"""A reading's trail point fades out over this long (a batch of 10 feature sets comes
about every 5 s at 30 frames a second)."""
MIN_TRAIL_ALPHA = 0.12
"""The oldest trail points stay this visible."""
PRESET_COLOUR = "#555555"
LABELS_BELOW = ("Afraid", "Proud", "Tired")
"""Presets named under their point (their neighbours' names are above theirs)."""
TIMELINE_COLOURS = {"Pleasure": "#2a9d3f", "Arousal": "#e07b00", "Dominance": "#3b5fc0"}
PLOT_SUFFIXES = (".png", ".svg", ".pdf")
"""What :func:`save_classification_plot` writes."""


_COLOURMAP: list = []
"""The colour map, once looked up (``matplotlib.colormaps[...]`` copies it every time)."""


def dominance_colours(dominance, alphas=None) -> np.ndarray:
    """(N, 4) RGBA for Dominance values (N,) in [-1, 1], with opacities ``alphas`` (N,)."""
    if not _COLOURMAP:
        from matplotlib import colormaps

        _COLOURMAP.append(colormaps[DOMINANCE_COLOURMAP])
    values = np.clip(np.asarray(dominance, dtype=float).reshape(-1), -1.0, 1.0)
    colours = _COLOURMAP[0]((values + 1.0) / 2.0)
    if alphas is not None:
        colours[:, 3] = np.asarray(alphas, dtype=float).reshape(-1)
    return colours


def trail_alphas(ages_seconds, fade_seconds: float = TRAIL_FADE_SECONDS) -> np.ndarray:
    """(N,) opacities of trail points ``ages_seconds`` (N,) old: 1 new, fading linearly to
    :data:`MIN_TRAIL_ALPHA` at ``fade_seconds`` and beyond."""
    ages = np.maximum(np.asarray(ages_seconds, dtype=float).reshape(-1), 0.0)
    return np.clip(1.0 - ages / fade_seconds, MIN_TRAIL_ALPHA, 1.0)


class PlaneArtists(NamedTuple):
    """The plane's points that change (each a matplotlib ``PathCollection``)."""

    trail: object
    final: object
    target: object
    sliders: object


_MARKERS = {"trail": ("o", 28, 0.4), "final": ("*", 190, 0.9), "target": ("D", 70, 1.2),
            "sliders": ("o", 95, 1.4)}
"""Artist -> (marker, size in points², edge width)."""
_LEGEND = {"trail": "latest readings", "final": "whole animation", "target": "edit target",
           "sliders": "sliders"}


def draw_plane(axes, colourbar_axes=None, fontsize: float = 7.0,
               legend: dict[str, str] | None = None, legend_below: float = 0.12,
               colourbar_label: str | None = "Dominance") -> None:
    """The still part of the PAD plane on ``axes``: limits, axes, grid, the ten presets with
    their names, a legend of the changing points (``legend``: artist name -> label,
    default all four; ``legend_below`` axes heights under the plane) and, on
    ``colourbar_axes``, the Dominance colour bar."""
    from matplotlib.cm import ScalarMappable
    from matplotlib.colors import Normalize
    from matplotlib.lines import Line2D

    from eemc.emotions import PRESETS

    axes.set_xlim(-1.05, 1.05)
    axes.set_ylim(-1.05, 1.05)
    axes.set_aspect("equal", adjustable="box")
    axes.axhline(0.0, color="#999999", linewidth=0.6, zorder=0)
    axes.axvline(0.0, color="#999999", linewidth=0.6, zorder=0)
    axes.grid(True, color="#e4e4e4", linewidth=0.5, zorder=0)
    axes.set_xlabel("Pleasure", fontsize=fontsize, labelpad=1)
    axes.set_ylabel("Arousal", fontsize=fontsize, labelpad=1)
    ticks, labels = [-1.0, -0.5, 0.0, 0.5, 1.0], ["-1", "-.5", "0", ".5", "1"]
    axes.set_xticks(ticks, labels)
    axes.set_yticks(ticks, labels)
    axes.tick_params(labelsize=fontsize - 1, length=2, pad=1)
    pads = np.array(list(PRESETS.values()))
    axes.scatter(pads[:, 0], pads[:, 1], s=22, c=dominance_colours(pads[:, 2]),
                 edgecolors=PRESET_COLOUR, linewidths=0.6, marker="s", zorder=2)
    for name, (pleasure, arousal, _) in PRESETS.items():
        below = name in LABELS_BELOW
        axes.annotate(name, (pleasure, arousal), xytext=(0, -4 if below else 4),
                      textcoords="offset points", ha="center", va="top" if below else "bottom",
                      fontsize=fontsize - 1, color=PRESET_COLOUR, zorder=2)
    handles = [Line2D([], [], linestyle="none", marker=_MARKERS[name][0],
                      markersize=np.sqrt(_MARKERS[name][1]) * 0.6, markeredgecolor="black",
                      markerfacecolor="none" if name == "sliders" else "#bbbbbb", label=label)
               for name, label in (legend or _LEGEND).items()]
    axes.legend(handles=handles, loc="upper center", bbox_to_anchor=(0.5, -legend_below), ncol=2,
                fontsize=fontsize - 1, frameon=False, handletextpad=0.2, columnspacing=0.8,
                borderaxespad=0.0)
    if colourbar_axes is not None:
        bar = axes.figure.colorbar(ScalarMappable(Normalize(-1.0, 1.0), DOMINANCE_COLOURMAP),
                                   cax=colourbar_axes, ticks=[-1, 0, 1])
        if colourbar_label:
            bar.set_label(colourbar_label, fontsize=fontsize, labelpad=1)
        bar.ax.tick_params(labelsize=fontsize - 1, length=2, pad=1)


def add_plane_artists(axes, animated: bool = False) -> PlaneArtists:
    """The changing points of the plane, empty (``animated``: drawn only when asked, for
    blitting)."""
    artists = {}
    for zorder, name in enumerate(PlaneArtists._fields, start=3):
        marker, size, edge = _MARKERS[name]
        artists[name] = axes.scatter([], [], s=size, marker=marker, linewidths=edge,
                                     edgecolors="black", zorder=zorder, animated=animated)
    return PlaneArtists(**artists)


def set_plane_artists(artists: PlaneArtists, trail=None, alphas=None, final=None, target=None,
                      sliders=None) -> None:
    """Move the changing points: ``trail`` (N, 3) readings with opacities ``alphas`` (N,),
    and single PAD points (3,) ``final``, ``target`` and ``sliders`` (None: not shown)."""
    trail = np.zeros((0, 3)) if trail is None or len(trail) == 0 else np.asarray(trail, float)
    alphas = np.ones(len(trail)) if alphas is None else alphas
    artists.trail.set_offsets(trail[:, :2])
    artists.trail.set_facecolor(dominance_colours(trail[:, 2], alphas))
    artists.trail.set_edgecolor(np.c_[np.zeros((len(trail), 3)), np.asarray(alphas) * 0.8])
    for artist, pad in ((artists.final, final), (artists.target, target)):
        points = np.zeros((0, 3)) if pad is None else np.asarray(pad, dtype=float).reshape(1, 3)
        artist.set_offsets(points[:, :2])
        artist.set_facecolor(dominance_colours(points[:, 2]))
    points = np.zeros((0, 3)) if sliders is None else np.asarray(sliders, float).reshape(1, 3)
    artists.sliders.set_offsets(points[:, :2])
    artists.sliders.set_facecolor("none")
    artists.sliders.set_edgecolor(dominance_colours(points[:, 2]))


def classification_figure(classification, title: str = ""):
    """A ``matplotlib.figure.Figure``: the batches' P, A, D over the file (left) and the PAD
    plane with the batches as a trail, oldest faintest, and the final reading (right).

    ``classification``: an :class:`eemc.classifier.Classification`.
    """
    from matplotlib.figure import Figure

    batches = np.array([batch.pad for batch in classification.batches], dtype=float)
    final = np.asarray(classification.final.pad, dtype=float)
    figure = Figure(figsize=(10.0, 4.4), dpi=100, layout="constrained")
    timeline, plane = figure.subplots(1, 2, width_ratios=[1.35, 1.0])
    from matplotlib.ticker import MaxNLocator

    numbers = np.arange(1, len(batches) + 1)
    for column, (name, colour) in enumerate(TIMELINE_COLOURS.items()):
        timeline.plot(numbers, batches[:, column], marker="o", markersize=3, color=colour,
                      label=name)
        timeline.axhline(final[column], color=colour, linestyle="--", linewidth=0.8)
    timeline.set_ylim(-1.05, 1.05)
    timeline.set_xlim(0.5, max(len(batches), 1) + 0.5)
    timeline.xaxis.set_major_locator(MaxNLocator(integer=True))
    timeline.set_xlabel("batch of feature sets, in file order")
    timeline.set_ylabel("PAD")
    timeline.grid(True, color="#e4e4e4")
    timeline.legend(loc="lower left", fontsize=8, ncol=3)
    timeline.set_title(f"{title}: per batch (dashed: whole file)" if title else
                       "per batch (dashed: whole file)", fontsize=10)
    bar = plane.inset_axes([1.04, 0.0, 0.04, 1.0])
    draw_plane(plane, colourbar_axes=bar, fontsize=8.5,
               legend={"trail": "batches (oldest faintest)", "final": "whole file"})
    artists = add_plane_artists(plane)
    ages = np.linspace(TRAIL_FADE_SECONDS, 0.0, len(batches)) if len(batches) > 1 else [0.0]
    set_plane_artists(artists, trail=batches, alphas=trail_alphas(ages), final=final)
    reading = classification.final
    plane.set_title(f"whole file: {reading.emotion} "
                    f"({', '.join(f'{v:+.2f}' for v in reading.pad)})", fontsize=10)
    return figure


def save_classification_plot(classification, path: str | os.PathLike, title: str = "") -> None:
    """Write :func:`classification_figure` to ``path`` (``.png``, ``.svg`` or ``.pdf``),
    atomically."""
    from eemc.files import atomic_path

    figure = classification_figure(classification, title)
    with atomic_path(path) as tmp:
        figure.savefig(tmp)
