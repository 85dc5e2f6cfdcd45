"""Statistics and figures of a user study's answers (thesis §6.2, Figs. 6.3-6.4,
Table 6.2, Appendix B).

Identification task (§6.2.1)
    Counts of each answer per clip type and intended emotion (clustered bars,
    Fig. 6.3).  Each (clip type, emotion) cell gets an exact one-sided binomial
    test of "correct more often than chance" (chance = 1 / number of answer
    options), Holm-adjusted over all cells.

Primed agreement task (§6.2.2)
    Likert scores per clip type for each emotion (box plots, Fig. 6.4).  A
    participant who rated several clips of one (clip type, emotion) contributes
    their mean.  Per emotion, a Friedman test across the clip types with
    participants as blocks (only participants who rated every clip type of that
    emotion), as in Table 6.2 / Fig. B.7; its p-values are also Holm-adjusted
    across the emotions, and the adjusted value decides significance (the thesis
    reports the raw ones, which the tables keep).  For each emotion whose
    Friedman test is significant, pairwise Wilcoxon signed-rank tests between
    clip types (Figs. B.8-B.12; zero differences dropped, as SPSS and SciPy's
    default do), Holm-adjusted within the emotion.

Holm (1979) step-down adjustment controls the family-wise error rate at
``alpha`` without assuming independence.  All tests are SciPy's
(``scipy.stats.binomtest``, ``friedmanchisquare``, ``wilcoxon``).
"""
from __future__ import annotations

import dataclasses
import itertools
import json
import math
import os
import warnings
from dataclasses import dataclass
from pathlib import Path
from typing import Sequence

import numpy as np

from eemc.files import atomic_path, atomic_write
from eemc.study.sheets import (CLIP_TYPE_LABELS, AnswerSheet, StudyKey, load_answers, load_key)

DEFAULT_ALPHA = 0.05


# ------------------------------------------------------------------ results
@dataclass(frozen=True)
class IdentificationCell:
    clip_type: str
    emotion: str
    counts: dict[str, int]
    """Answer option -> number of participants who chose it."""
    num_answers: int
    num_correct: int
    chance: float
    p_value: float
    """Exact one-sided binomial test: correct more often than chance."""
    p_holm: float
    significant: bool

    @property
    def accuracy(self) -> float:
        return self.num_correct / self.num_answers if self.num_answers else math.nan


@dataclass(frozen=True)
class AgreementSummary:
    emotion: str
    clip_type: str
    num_participants: int
    mean: float
    median: float
    q1: float
    q3: float


@dataclass(frozen=True)
class FriedmanResult:
    emotion: str
    clip_types: tuple[str, ...]
    num_participants: int
    """Blocks: participants who rated every clip type of this emotion."""
    statistic: float
    """Chi-square (tie-corrected), ``len(clip_types) - 1`` degrees of freedom."""
    df: int
    p_value: float
    p_holm: float
    """Holm-adjusted across the emotions."""
    mean_ranks: dict[str, float]
    significant: bool


@dataclass(frozen=True)
class WilcoxonResult:
    emotion: str
    first: str
    second: str
    num_participants: int
    """Participants who rated both."""
    num_nonzero: int
    """Non-zero differences (the ones the test ranks)."""
    statistic: float
    p_value: float
    p_holm: float
    """Holm-adjusted within the emotion's pairs."""
    median_difference: float
    """Median of second minus first."""
    significant: bool


@dataclass(frozen=True)
class StudyAnalysis:
    alpha: float
    emotions: tuple[str, ...]
    clip_types: tuple[str, ...]
    answer_options: tuple[str, ...]
    num_participants: dict[str, int]
    """Task -> participants with at least one answer."""
    num_unanswered: int
    identification: tuple[IdentificationCell, ...]
    agreement: tuple[AgreementSummary, ...]
    friedman: tuple[FriedmanResult, ...]
    wilcoxon: tuple[WilcoxonResult, ...]
    notes: tuple[str, ...] = ()

    def to_json(self) -> dict:
        return dataclasses.asdict(self)

    @property
    def significant_findings(self) -> list[str]:
        """One line per significant test, for summaries."""
        lines = [f"identification {c.clip_type}/{c.emotion} above chance (p_holm={c.p_holm:.3g})"
                 for c in self.identification if c.significant]
        lines += [f"friedman {f.emotion} (p_holm={f.p_holm:.3g})"
                  for f in self.friedman if f.significant]
        lines += [f"wilcoxon {w.emotion}: {w.first} vs {w.second} (p_holm={w.p_holm:.3g})"
                  for w in self.wilcoxon if w.significant]
        return lines


# -------------------------------------------------------------- statistics
def holm(p_values: Sequence[float]) -> list[float]:
    """Holm step-down adjusted p-values (same order as given; NaN stays NaN)."""
    values = np.asarray(p_values, dtype=float)
    adjusted = np.full(values.shape, math.nan)
    finite = np.flatnonzero(np.isfinite(values))
    order = finite[np.argsort(values[finite], kind="stable")]
    count = order.size
    running = 0.0
    for rank, index in enumerate(order):
        running = max(running, min(1.0, (count - rank) * values[index]))
        adjusted[index] = running
    return adjusted.tolist()


def _friedman(matrix: np.ndarray) -> tuple[float, float]:
    """Friedman chi-square and p of (blocks, treatments) scores; (0, 1) when every
    block ties all treatments (SciPy divides by zero there)."""
    from scipy import stats

    if np.all(matrix == matrix[:, :1]):
        return 0.0, 1.0
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        result = stats.friedmanchisquare(*matrix.T)
    statistic, p = float(result.statistic), float(result.pvalue)
    if not math.isfinite(p):
        return 0.0, 1.0
    return statistic, p


def _wilcoxon(first: np.ndarray, second: np.ndarray) -> tuple[float, float, int]:
    """Wilcoxon signed-rank statistic, two-sided p and number of non-zero differences."""
    from scipy import stats

    differences = second - first
    nonzero = int(np.count_nonzero(differences))
    if nonzero == 0:
        return 0.0, 1.0, 0
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)  # "sample size too small for normal approx."
        result = stats.wilcoxon(first, second, zero_method="wilcox", alternative="two-sided")
    return float(result.statistic), float(result.pvalue), nonzero


def _rankdata_rows(matrix: np.ndarray) -> np.ndarray:
    from scipy import stats

    return np.apply_along_axis(stats.rankdata, 1, matrix)


def analyze(key: StudyKey, sheet: AnswerSheet, alpha: float = DEFAULT_ALPHA) -> StudyAnalysis:
    """All the tests of thesis §6.2 on one answer sheet (see the module docstring)."""
    if not 0.0 < alpha < 1.0:
        raise ValueError(f"alpha must be in (0, 1), not {alpha}")
    clip_types = key.clip_types
    notes: list[str] = []
    identification = _identification(key, sheet, clip_types, alpha)
    per_participant = _agreement_per_participant(key, sheet)
    agreement = _agreement_summaries(key, clip_types, per_participant)
    friedman, matrices = _friedman_tests(key, clip_types, per_participant, alpha, notes)
    wilcoxon = _wilcoxon_tests(key, per_participant, friedman, matrices, alpha)
    participants = {task: len({a.participant for a in sheet.of_task(task)})
                    for task in ("identification", "agreement")}
    return StudyAnalysis(alpha=alpha, emotions=key.emotions, clip_types=clip_types,
                         answer_options=key.answer_options, num_participants=participants,
                         num_unanswered=sheet.num_unanswered, identification=identification,
                         agreement=tuple(agreement), friedman=friedman, wilcoxon=tuple(wilcoxon),
                         notes=tuple(notes) + key.notes)


def _identification(key: StudyKey, sheet: AnswerSheet, clip_types, alpha: float
                    ) -> tuple[IdentificationCell, ...]:
    """Identification: counts and binomial tests per (clip type, emotion), Holm-corrected."""
    from scipy import stats

    chance = 1.0 / len(key.answer_options)
    raw_cells = []
    for clip_type in clip_types:
        for emotion in key.emotions:
            answers = [a.value for a in sheet.of_task("identification")
                       if key.clips[a.clip].clip_type == clip_type
                       and key.clips[a.clip].emotion == emotion]
            counts = {option: answers.count(option) for option in key.answer_options}
            correct = counts.get(emotion, 0)
            p = (float(stats.binomtest(correct, len(answers), chance, alternative="greater").pvalue)
                 if answers else math.nan)
            raw_cells.append((clip_type, emotion, counts, len(answers), correct, p))
    cell_holm = holm([cell[-1] for cell in raw_cells])
    return tuple(
        IdentificationCell(clip_type=t, emotion=e, counts=c, num_answers=n, num_correct=k,
                           chance=chance, p_value=p, p_holm=ph,
                           significant=bool(math.isfinite(ph) and ph < alpha))
        for (t, e, c, n, k, p), ph in zip(raw_cells, cell_holm))


def _agreement_per_participant(key: StudyKey, sheet: AnswerSheet
                               ) -> dict[tuple[str, str], dict[str, float]]:
    """Agreement: {(emotion, clip type): {participant: mean score}}."""
    scores: dict[tuple[str, str], dict[str, list[int]]] = {}
    for a in sheet.of_task("agreement"):
        info = key.clips[a.clip]
        scores.setdefault((info.emotion, info.clip_type), {}).setdefault(a.participant, []).append(a.value)
    return {cell: {p: float(np.mean(v)) for p, v in by.items()}
            for cell, by in scores.items()}


def _agreement_summaries(key: StudyKey, clip_types, per_participant) -> list[AgreementSummary]:
    """Mean, median and quartiles of the participants' agreement per (emotion, clip type)."""
    agreement = []
    for emotion in key.emotions:
        for clip_type in clip_types:
            values = np.array(list(per_participant.get((emotion, clip_type), {}).values()))
            if values.size == 0:
                continue
            q1, median, q3 = np.percentile(values, [25, 50, 75])
            agreement.append(AgreementSummary(emotion, clip_type, int(values.size),
                                              float(values.mean()), float(median),
                                              float(q1), float(q3)))
    return agreement


def _friedman_tests(key: StudyKey, clip_types, per_participant, alpha: float, notes: list[str]):
    """Friedman tests per emotion across clip types (Holm-corrected), and each emotion's
    (clip types, participants, score matrix); why a test was left out goes in ``notes``."""
    friedman_raw = []
    matrices: dict[str, tuple[tuple[str, ...], list[str], np.ndarray]] = {}
    for emotion in key.emotions:
        types = tuple(t for t in clip_types if (emotion, t) in per_participant)
        if len(types) < 3:
            if types:
                notes.append(f"{emotion}: only {len(types)} clip type(s) rated; the Friedman "
                             "test needs 3 or more (pairwise Wilcoxon tests are still run)")
        blocks = sorted(set.intersection(*(set(per_participant[(emotion, t)]) for t in types))
                        ) if types else []
        matrix = np.array([[per_participant[(emotion, t)][p] for t in types] for p in blocks],
                          dtype=float).reshape(len(blocks), len(types))
        matrices[emotion] = (types, blocks, matrix)
        if len(types) >= 3 and len(blocks) >= 2:
            statistic, p = _friedman(matrix)
            ranks = _rankdata_rows(matrix).mean(axis=0)
            friedman_raw.append((emotion, types, len(blocks), statistic, p,
                                 dict(zip(types, (float(r) for r in ranks)))))
        elif len(types) >= 3:
            notes.append(f"{emotion}: fewer than 2 participants rated every clip type; "
                         "no Friedman test")
    friedman_holm = holm([row[4] for row in friedman_raw])
    friedman = tuple(
        FriedmanResult(emotion=e, clip_types=t, num_participants=n, statistic=s, df=len(t) - 1,
                       p_value=p, p_holm=ph, mean_ranks=r, significant=bool(ph < alpha))
        for (e, t, n, s, p, r), ph in zip(friedman_raw, friedman_holm))
    return friedman, matrices


def _wilcoxon_tests(key: StudyKey, per_participant, friedman, matrices, alpha: float
                    ) -> list[WilcoxonResult]:
    """Post hoc Wilcoxon signed-rank tests between clip types, Holm-corrected per emotion."""
    # Post hoc Wilcoxon where the Friedman test found a difference (thesis §6.2.2),
    # or where only two clip types exist (then the Wilcoxon test is the only test).
    tested = {f.emotion for f in friedman if f.significant}
    tested |= {e for e, (types, _, _) in matrices.items() if len(types) == 2}
    wilcoxon = []
    for emotion in key.emotions:
        if emotion not in tested:
            continue
        types = matrices[emotion][0]
        rows = []
        for first, second in itertools.combinations(types, 2):
            both = sorted(set(per_participant[(emotion, first)]) & set(per_participant[(emotion, second)]))
            x = np.array([per_participant[(emotion, first)][p] for p in both])
            y = np.array([per_participant[(emotion, second)][p] for p in both])
            if len(both) == 0:
                continue
            statistic, p, nonzero = _wilcoxon(x, y)
            rows.append((first, second, len(both), nonzero, statistic, p,
                         float(np.median(y - x))))
        for (first, second, n, nz, s, p, med), ph in zip(rows, holm([r[5] for r in rows])):
            wilcoxon.append(WilcoxonResult(emotion, first, second, n, nz, s, p, ph, med,
                                           bool(ph < alpha)))
    return wilcoxon


# ------------------------------------------------------------------ figures
def _save_figure(figure, path: Path) -> None:
    with atomic_path(path) as tmp:
        figure.savefig(tmp, dpi=110, bbox_inches="tight")


def identification_figure(analysis: StudyAnalysis, clip_type: str, path: str | os.PathLike) -> None:
    """Clustered bars (Fig. 6.3): per intended emotion, how many chose each answer."""
    from matplotlib.figure import Figure

    cells = {c.emotion: c for c in analysis.identification if c.clip_type == clip_type}
    emotions = list(analysis.emotions)
    options = list(analysis.answer_options)
    figure = Figure(figsize=(9, 3.6))
    axes = figure.subplots()
    width = 0.8 / len(options)
    colours = [f"C{i % 10}" for i in range(len(options))]
    for j, option in enumerate(options):
        heights = [cells[e].counts.get(option, 0) if e in cells else 0 for e in emotions]
        positions = np.arange(len(emotions)) + (j - (len(options) - 1) / 2) * width
        bars = axes.bar(positions, heights, width, label=option, color=colours[j])
        for bar, emotion in zip(bars, emotions):
            if option == emotion:  # outline the correct answer
                bar.set_edgecolor("black")
                bar.set_linewidth(1.5)
    axes.set_xticks(np.arange(len(emotions)), emotions)
    axes.set_xlabel("intended emotion (black outline: correct answer)")
    axes.set_ylabel("answers")
    axes.set_title(f"Identification: {CLIP_TYPE_LABELS.get(clip_type, clip_type)}")
    axes.legend(fontsize="small", ncols=1, loc="upper left", bbox_to_anchor=(1.0, 1.0))
    _save_figure(figure, Path(path))


def agreement_figure(analysis: StudyAnalysis, scores: dict[tuple[str, str], list[float]],
                     path: str | os.PathLike, likert: tuple[int, int] = (1, 5)) -> None:
    """Box plots (Fig. 6.4): one panel per emotion, one box per clip type."""
    from matplotlib.figure import Figure

    emotions = list(analysis.emotions)
    columns = min(3, len(emotions))
    rows = math.ceil(len(emotions) / columns)
    figure = Figure(figsize=(4.2 * columns, 3.4 * rows))
    axes = np.atleast_1d(figure.subplots(rows, columns, squeeze=False)).ravel()
    for ax, emotion in zip(axes, emotions):
        types = [t for t in analysis.clip_types if scores.get((emotion, t))]
        if types:
            ax.boxplot([scores[(emotion, t)] for t in types], widths=0.6)
            ax.set_xticks(np.arange(1, len(types) + 1),
                          [CLIP_TYPE_LABELS.get(t, t).replace(" (", "\n(") for t in types],
                          fontsize="x-small")
        ax.set_ylim(likert[0] - 0.3, likert[1] + 0.3)
        ax.set_title(emotion)
        ax.set_ylabel("agreement")
    for ax in axes[len(emotions):]:
        ax.set_visible(False)
    figure.suptitle("Primed agreement (1 = completely disagree, 5 = completely agree)")
    figure.tight_layout()
    _save_figure(figure, Path(path))


# ------------------------------------------------------------------- report
def _p(value: float) -> str:
    if not math.isfinite(value):
        return "n/a"
    return "<0.001" if value < 0.001 else f"{value:.3f}"


def _label(clip_type: str) -> str:
    return CLIP_TYPE_LABELS.get(clip_type, clip_type)


def report_markdown(analysis: StudyAnalysis, figures: dict[str, str]) -> str:
    """The Markdown report; ``figures`` maps figure role -> relative file name."""
    a = analysis
    lines = ["# User study results", "",
             f"Participants: {a.num_participants['identification']} (identification task), "
             f"{a.num_participants['agreement']} (primed agreement task); "
             f"unanswered rows skipped: {a.num_unanswered}.  Significance level alpha = {a.alpha}; "
             "p-values are Holm-adjusted as stated under each table.", ""]
    if a.notes:
        lines += ["Notes:", ""] + [f"- {note}" for note in a.notes] + [""]
    for section in (_summary_lines(a), _identification_lines(a, figures),
                    _agreement_lines(a, figures), _friedman_lines(a), _wilcoxon_lines(a)):
        lines += section
    return "\n".join(lines)


def _summary_lines(a: StudyAnalysis) -> list[str]:
    """The summary: how many cells and tests came out significant."""
    lines = ["## Summary", ""]
    above = [c for c in a.identification if c.significant]
    tested_cells = [c for c in a.identification if c.num_answers]
    lines.append(f"- Identification above chance: {len(above)} of {len(tested_cells)} "
                 "(clip type, emotion) cells" + (": " + ", ".join(
                     f"{_label(c.clip_type)} {c.emotion}" for c in above) if above else "") + ".")
    significant = [f.emotion for f in a.friedman if f.significant]
    lines.append(f"- Friedman test significant for {len(significant)} of {len(a.friedman)} "
                 "emotions" + (": " + ", ".join(significant) if significant else "") + ".")
    pairs = [w for w in a.wilcoxon if w.significant]
    lines.append(f"- Wilcoxon pairs significant: {len(pairs)} of {len(a.wilcoxon)} tested.")
    lines.append("")
    return lines


def _identification_lines(a: StudyAnalysis, figures: dict[str, str]) -> list[str]:
    """Emotion identification (thesis §6.2.1): accuracy and most chosen answer tables."""
    lines = ["## Emotion identification (thesis §6.2.1, Fig. 6.3)", "",
             f"Share of participants who picked the intended emotion; chance is "
             f"1/{len(a.answer_options)} = {1 / len(a.answer_options):.2f}.  "
             "Exact one-sided binomial test against chance, Holm-adjusted over all cells; "
             "* marks p_holm < alpha.", ""]
    lines += ["| clip type | " + " | ".join(a.emotions) + " |",
              "|---|" + "---|" * len(a.emotions)]
    cells = {(c.clip_type, c.emotion): c for c in a.identification}
    for clip_type in a.clip_types:
        row = []
        for emotion in a.emotions:
            c = cells[(clip_type, emotion)]
            row.append("n/a" if not c.num_answers else
                       f"{c.num_correct}/{c.num_answers} ({c.accuracy:.0%}){' *' if c.significant else ''}")
        lines.append(f"| {_label(clip_type)} | " + " | ".join(row) + " |")
    lines.append("")
    for clip_type in a.clip_types:
        name = figures.get(f"identification_{clip_type}")
        if name:
            lines += [f"![identification, {_label(clip_type)}]({name})", ""]
    lines += ["Most chosen answer per clip type and intended emotion:", "",
              "| clip type | " + " | ".join(a.emotions) + " |", "|---|" + "---|" * len(a.emotions)]
    for clip_type in a.clip_types:
        row = []
        for emotion in a.emotions:
            c = cells[(clip_type, emotion)]
            top = max(c.counts.values()) if c.num_answers else 0
            row.append(", ".join(o for o, n in c.counts.items() if n == top and n > 0) or "n/a")
        lines.append(f"| {_label(clip_type)} | " + " | ".join(row) + " |")
    lines.append("")
    return lines


def _agreement_lines(a: StudyAnalysis, figures: dict[str, str]) -> list[str]:
    """Primed emotion agreement (thesis §6.2.2): median and quartiles per clip type."""
    lines = ["## Primed emotion agreement (thesis §6.2.2, Fig. 6.4)", ""]
    name = figures.get("agreement")
    if name:
        lines += [f"![agreement box plots]({name})", ""]
    lines += ["Median [quartiles] of agreement scores:", "",
              "| emotion | " + " | ".join(_label(t) for t in a.clip_types) + " |",
              "|---|" + "---|" * len(a.clip_types)]
    summary = {(s.emotion, s.clip_type): s for s in a.agreement}
    for emotion in a.emotions:
        row = []
        for t in a.clip_types:
            s = summary.get((emotion, t))
            row.append("n/a" if s is None else f"{s.median:.1f} [{s.q1:.1f}, {s.q3:.1f}] (n={s.num_participants})")
        lines.append(f"| {emotion} | " + " | ".join(row) + " |")
    lines.append("")
    return lines


def _friedman_lines(a: StudyAnalysis) -> list[str]:
    """The Friedman test per emotion (Table 6.2)."""
    lines = ["### Friedman test per emotion (Table 6.2, Fig. B.7)", "",
             "Across clip types, participants as blocks.  p_holm: Holm-adjusted across emotions; "
             "it decides significance.", "",
             "| emotion | N | chi-square | df | p (asymp.) | p_holm | significant | mean ranks |",
             "|---|---|---|---|---|---|---|---|"]
    for f in a.friedman:
        ranks = ", ".join(f"{_label(t)} {r:.2f}" for t, r in f.mean_ranks.items())
        lines.append(f"| {f.emotion} | {f.num_participants} | {f.statistic:.3f} | {f.df} | "
                     f"{_p(f.p_value)} | {_p(f.p_holm)} | {'yes' if f.significant else 'no'} | {ranks} |")
    if not a.friedman:
        lines.append("| (no emotion had 3 or more clip types rated) | | | | | | | |")
    lines.append("")
    return lines


def _wilcoxon_lines(a: StudyAnalysis) -> list[str]:
    """The post hoc Wilcoxon signed-rank tests (Figs. B.8-B.12)."""
    lines = ["### Wilcoxon signed-rank tests (Figs. B.8-B.12)", "",
             "Run for each emotion whose Friedman test is significant.  Two-sided; "
             "median difference = second minus first; p_holm: Holm-adjusted within the emotion.", ""]
    if not a.wilcoxon:
        lines += ["No emotion had a significant Friedman test, so no pairwise tests were run.", ""]
    for emotion in a.emotions:
        rows = [w for w in a.wilcoxon if w.emotion == emotion]
        if not rows:
            continue
        lines += [f"**{emotion}**", "",
                  "| first | second | N | non-zero | W | median diff. | p | p_holm | significant |",
                  "|---|---|---|---|---|---|---|---|---|"]
        for w in rows:
            lines.append(f"| {_label(w.first)} | {_label(w.second)} | {w.num_participants} | "
                         f"{w.num_nonzero} | {w.statistic:.1f} | {w.median_difference:+.2f} | "
                         f"{_p(w.p_value)} | {_p(w.p_holm)} | {'yes' if w.significant else 'no'} |")
        lines.append("")
    return lines

def analyze_files(answers: str | os.PathLike, key_path: str | os.PathLike,
                  out_dir: str | os.PathLike, alpha: float = DEFAULT_ALPHA) -> StudyAnalysis:
    """Read the answer sheet and key, write ``report.md``, ``results.json`` and the PNGs
    into ``out_dir``; return the analysis.  Inputs are checked before anything is written.
    """
    key = load_key(key_path)
    sheet = load_answers(answers, key)
    analysis = analyze(key, sheet, alpha)
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    figures: dict[str, str] = {}
    for clip_type in analysis.clip_types:
        if any(c.num_answers for c in analysis.identification if c.clip_type == clip_type):
            name = f"identification_{clip_type}.png"
            identification_figure(analysis, clip_type, out / name)
            figures[f"identification_{clip_type}"] = name
    scores: dict[tuple[str, str], list[float]] = {}
    by_participant: dict[tuple[str, str, str], list[int]] = {}
    for a in sheet.of_task("agreement"):
        info = key.clips[a.clip]
        by_participant.setdefault((info.emotion, info.clip_type, a.participant), []).append(a.value)
    for (emotion, clip_type, _), values in by_participant.items():
        scores.setdefault((emotion, clip_type), []).append(float(np.mean(values)))
    if scores:
        agreement_figure(analysis, scores, out / "agreement_boxplots.png", key.likert)
        figures["agreement"] = "agreement_boxplots.png"
    with atomic_write(out / "results.json") as handle:
        json.dump(analysis.to_json(), handle, indent=2)
        handle.write("\n")
    with atomic_write(out / "report.md") as handle:
        handle.write(report_markdown(analysis, figures))
        handle.write("\n")
    return analysis
