"""Closed-loop fitting of the rule parameters through the edit's measured response.

The thesis fits each rule coefficient open-loop (Eq. 4.1, :mod:`coefficients`): it
assumes that the features a rule affects scale with its coefficient.  They do not:
a time warp scales accelerations by about k^2 and leaves distances alone, the chest
rule g2 slumps for c2 < 1 and straightens for c2 > 1 (two different movements), and
the rules move each other's features (a slumped chest brings the hands and the neck
forward).  The edit that results lands far from the target (2 of 12 nearest-emotion
hits in ``docs/synthesis_results.md`` before this module).  So the default fit reads
the features of the *actually edited* motion, through a measured linearisation:

1. **Response** (:func:`measure_response`, once per baseline): the rule parameters
   theta = (log tempo, log stride, c1, ..., c9) are stepped one at a time one and two
   steps up and down from the identity theta0 = (0, 0, 1, ..., 1) and the baseline is
   edited with each (1 + 4P edits, P parameters); the mean feature sets of the probes
   give, per parameter and side, a parabola through the identity and its two probes.  A
   parameter above its identity moves the features along its upper parabola, below along
   its lower one, so g2's two movements are each measured, and a change that grows
   faster than the coefficient (a bowed head brings the neck to the chest as 1 - cos of
   its angle) is not extrapolated as a straight line.
2. **Target** (:func:`relative_target`): the generator's features for the target PAD,
   *relative* to its features for the PAD the baseline already shows (neutral unless
   known): baseline mean + G(target) - G(reference).  A generator trained on many
   actors gives each emotion's features of an average actor; the baseline is one
   actor, with its own size and pace, and an absolute target would ask the edit to
   turn it into the average actor first.  The difference between two emotions is what
   the rules should add.
3. **Fit** (:func:`fit_response`): SciPy's bounded Powell minimises the squared error
   between the modelled features and the target, each feature in the generator's
   standardised units (its scaler), plus a small ridge pulling every parameter to the
   identity (so parameters the features do not see stay put), started at the bounded
   least-squares answer of the averaged slopes improved by a grid search of each parameter.

Conventions: ``theta`` (P,) is (log k, log s, c1, ..., c9) in :data:`PARAMETER_NAMES`
order for the shipped rules (the coefficients in their rule table's order); features
(F,) are raw LMA features in the generator's units.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Callable, NamedTuple, Sequence

import numpy as np

PACE_PARAMETERS: tuple[str, ...] = ("tempo", "stride")
"""The two pace parameters ahead of the rule coefficients in ``theta`` (as logarithms)."""


@dataclass(frozen=True)
class ResponseConfig:
    """How the rule parameters are fitted; part of :class:`SynthesisConfig`."""

    fit: str = "response"
    """"response": closed-loop through the measured response (this module);
    "eq_4_1": the thesis's open-loop Eq. 4.1 (:mod:`coefficients`, :func:`pace.fit_pace`)."""
    coefficient_step: float = 0.3
    """Half the distance of the farthest probe of each rule coefficient, up and down (the
    probes sit at two steps, and with ``probes_per_side`` 2 at one step too); the fit stays
    within two steps."""
    pace_step: float = 1.25
    """Factor the tempo and the stride are stepped by, up and down by its inverse (the
    farthest probes at 1.25^2 = 1.56 and its inverse 0.64, as far as the fit goes)."""
    coefficient_bounds: tuple[float, float] = (0.4, 1.6)
    """Bounds of every rule coefficient in this fit (and no further than two probe steps
    from 1).  Eq. 4.1 keeps [0.5, 1.5] because it cannot see what a coefficient does to
    the pose; here the measured response does.  The pose stays feasible: the IK solver
    and the foot lock bound it."""
    probes_per_side: int = 2
    """2: probes one and two steps out on each side and a parabola through them (53 probe
    edits for the shipped rules, before the :attr:`interacting` pairs'), which follows the
    curvature of, e.g., a bowed head's neck-chest distance; 1: one probe two steps out and a
    straight line to it (27, half the time, and edits that land further from their
    targets)."""
    ridge: float = 0.05
    """Weight of sum((theta - theta0) / step)^2 beside the standardised squared error."""
    z_limit: float | None = 4.0
    """Standard scores (of the generator's training clips) at which a feature's error
    saturates (:func:`fit_response`): a feature the target takes further than any rule can
    follow (a head lowered further than the rules can take it) counts no more than one four
    deviations off, so it does not drag every other feature with it; None: plain squared
    errors."""
    interacting: tuple[str, ...] = ("c3.1", "c3.2", "c3.3", "c4", "c8")
    """Parameters (``"tempo"``, ``"stride"`` or a rule coefficient's name, as ``"c3.1"``)
    whose pairwise interactions are probed too: for each pair, one step
    each way of both at once, four probes, give a cross term per side (4 x 10 = 40 more probe
    edits for these five).  The arm rules are solved together (``rules.calibrate_arms``
    sizes the elbows' bend after the abduction and the swing), so one arm rule's effect
    depends on the others': alone, the elbows' bend c3.2 brings the neutral walk's left hand
    no nearer the body, with c4 and c8 it takes back the hand's inward move they give.
    Empty: each parameter's own change only."""
    keyframe_step: int = 10
    """Frames between the keyframes the probe edits solve (the edit itself solves every
    ``SynthesisConfig.keyframe_step``-th): the rules' offsets change slowly over a gait
    cycle, and the window means the response reads hardly see the difference, at half the
    IK's cost."""
    seconds: float = 4.0
    """The response is measured on at most this much of the baseline (its first
    seconds; a longer clip's windows repeat its gait cycles)."""

    def __post_init__(self) -> None:
        low, high = (float(v) for v in self.coefficient_bounds)
        if not (math.isfinite(low) and math.isfinite(high) and 0.0 < low <= 1.0 <= high):
            raise ValueError("ResponseConfig.coefficient_bounds must satisfy 0 < low <= 1 <= high")
        object.__setattr__(self, "coefficient_bounds", (low, high))
        if self.fit not in FITS:
            raise ValueError(f"ResponseConfig.fit must be one of {FITS}, not {self.fit!r}")
        if not (math.isfinite(self.coefficient_step) and 0.0 < self.coefficient_step < 0.5):
            raise ValueError("ResponseConfig.coefficient_step must be in (0, 0.5)")
        if not (math.isfinite(self.pace_step) and self.pace_step > 1.0):
            raise ValueError("ResponseConfig.pace_step must be > 1")
        if not (math.isfinite(self.ridge) and self.ridge >= 0.0):
            raise ValueError("ResponseConfig.ridge must be >= 0")
        if self.z_limit is not None and not (math.isfinite(self.z_limit) and self.z_limit > 0.0):
            raise ValueError("ResponseConfig.z_limit must be > 0 or None")
        if self.probes_per_side not in (1, 2):
            raise ValueError("ResponseConfig.probes_per_side must be 1 or 2")
        object.__setattr__(self, "interacting", tuple(str(name) for name in self.interacting))
        if len(set(self.interacting)) != len(self.interacting):
            raise ValueError("ResponseConfig.interacting names a parameter twice")
        if int(self.keyframe_step) != self.keyframe_step or self.keyframe_step < 1:
            raise ValueError("ResponseConfig.keyframe_step must be a whole number >= 1")
        if not (math.isfinite(self.seconds) and self.seconds > 0.0):
            raise ValueError("ResponseConfig.seconds must be > 0")

    def steps(self, num_coefficients: int, with_pace: bool) -> np.ndarray:
        """(P,) the probe step of each parameter (pace first, as logarithms)."""
        pace = [math.log(self.pace_step)] * len(PACE_PARAMETERS) if with_pace else []
        return np.array(pace + [self.coefficient_step] * num_coefficients)


FITS: tuple[str, ...] = ("response", "eq_4_1")


def identity_theta(num_coefficients: int, with_pace: bool) -> np.ndarray:
    """(P,) the parameters of no edit: log pace 0, coefficients 1."""
    pace = [0.0] * len(PACE_PARAMETERS) if with_pace else []
    return np.array(pace + [1.0] * num_coefficients)


class Response(NamedTuple):
    """How a baseline's mean features follow the rule parameters: on each side of the
    identity, per parameter, a parabola through the identity and two probes."""

    base: np.ndarray
    """(F,) mean features of the baseline edited at the identity (the IK's own round trip
    included, so that a probe's change is the rule's alone)."""
    up: np.ndarray
    """(F, P) slope at the identity of each parameter moving up."""
    down: np.ndarray
    """(F, P) slope at the identity of each parameter moving down."""
    up_curvature: np.ndarray
    """(F, P) second-order term above the identity (change = up d + up_curvature d^2)."""
    down_curvature: np.ndarray
    """(F, P) second-order term below the identity (d < 0)."""
    identity: np.ndarray
    """(P,) the identity parameters theta0."""
    with_pace: bool
    """Whether theta starts with (log tempo, log stride)."""
    pairs: np.ndarray = np.zeros((0, 2), dtype=int)
    """(Q, 2) indices into theta of the parameter pairs whose interaction is modelled."""
    cross: np.ndarray | None = None
    """(F, 4Q) cross terms, None when no pair is modelled: for each pair (i, j), the change
    per unit of d_i d_j with both above, i above and j below, i below and j above, both below
    the identity (the interaction's part of a probe that steps both: f(i, j) - f(i) - f(j)
    + f(0))."""

    def matrix(self) -> np.ndarray:
        """(F, 4P + 4Q) the model as one matrix: change = matrix @ :meth:`terms`."""
        blocks = [self.up, self.up_curvature, self.down, self.down_curvature]
        return np.hstack(blocks if self.cross is None else blocks + [self.cross])

    def terms(self, theta: np.ndarray) -> np.ndarray:
        """(4P + 4Q,) what :meth:`matrix` multiplies for ``theta`` (P,): above, above^2,
        below, below^2 (above = max(d, 0), below = min(d, 0), d = theta - identity), then
        the modelled pairs' :func:`pair_products`."""
        delta = np.asarray(theta, dtype=float) - self.identity
        above, below = np.maximum(delta, 0.0), np.minimum(delta, 0.0)
        terms = [above, above * above, below, below * below]
        if self.cross is not None:
            terms.append(pair_products(above, below, self.pairs))
        return np.concatenate(terms)

    def predict(self, theta: np.ndarray) -> np.ndarray:
        """(F,) the modelled mean features after an edit with ``theta`` (P,): the sum of
        each parameter's own change and of the modelled pairs' interactions."""
        return self.base + self.matrix() @ self.terms(theta)


def pair_products(above: np.ndarray, below: np.ndarray, pairs: np.ndarray) -> np.ndarray:
    """(4Q,) for each pair (i, j) of ``pairs`` (Q, 2): above_i above_j, above_i below_j,
    below_i above_j, below_i below_j (``above`` = max(d, 0), ``below`` = min(d, 0), (P,)):
    each nonzero only in its own quadrant of (d_i, d_j), where it is d_i d_j."""
    i, j = pairs[:, 0], pairs[:, 1]
    return np.stack([above[i] * above[j], above[i] * below[j], below[i] * above[j],
                     below[i] * below[j]], axis=1).reshape(-1)


def measure_response(edit_features: Callable[[np.ndarray], np.ndarray], num_coefficients: int,
                     with_pace: bool, config: ResponseConfig = ResponseConfig(),
                     interacting: Sequence[int] = ()) -> Response:
    """The response of ``edit_features(theta) -> (F,)`` (the mean features of the baseline
    edited with ``theta``) from probe edits, each parameter stepped up and down alone.

    ``config.probes_per_side`` 1 (1 + 2P edits): one probe two of its
    :meth:`ResponseConfig.steps` out on each side, and a straight line to it (no curvature).
    2 (1 + 4P edits): probes one and two steps out, which fix that side's parabola
    f(d) = a d + b d^2: b = (f(2s) - 2 f(s)) / (2 s^2), a = (4 f(s) - f(2s)) / (2 s) (f
    relative to the identity's features).  Then, for each pair of the ``interacting``
    indices into theta, four probes stepping both at once, one near step each way (4 edits
    a pair): the cross term of each quadrant, (f(i, j) - f(i) - f(j) + f(0)) / (d_i d_j)."""
    identity = identity_theta(num_coefficients, with_pace)
    steps = config.steps(num_coefficients, with_pace)
    base = np.asarray(edit_features(identity), dtype=float)
    shape = (base.shape[0], identity.shape[0])
    slopes = {1.0: np.zeros(shape), -1.0: np.zeros(shape)}
    curvatures = {1.0: np.zeros(shape), -1.0: np.zeros(shape)}
    multiples = (2.0,) if config.probes_per_side == 1 else (1.0, 2.0)
    near_changes: dict[tuple[int, float], np.ndarray] = {}
    for i, step in enumerate(steps):
        for sign in (1.0, -1.0):
            changes = []
            for multiple in multiples:
                theta = identity.copy()
                theta[i] += sign * multiple * step
                changes.append(np.asarray(edit_features(theta), dtype=float) - base)
            near_changes[(i, sign)] = changes[0]
            signed = sign * step
            if len(changes) == 1:          # a straight line to the probe two steps out
                slopes[sign][:, i] = changes[0] / (2.0 * signed)
                continue
            near, far = changes
            curvatures[sign][:, i] = (far - 2.0 * near) / (2.0 * signed * signed)
            slopes[sign][:, i] = (4.0 * near - far) / (2.0 * signed)
    pairs = np.array([(i, j) for n, i in enumerate(interacting) for j in interacting[n + 1:]],
                     dtype=int).reshape(-1, 2)
    cross = np.zeros((base.shape[0], 4 * len(pairs)))
    near = multiples[0]
    for q, (i, j) in enumerate(pairs):
        for k, (sign_i, sign_j) in enumerate(((1.0, 1.0), (1.0, -1.0), (-1.0, 1.0), (-1.0, -1.0))):
            theta = identity.copy()
            theta[i] += sign_i * near * steps[i]
            theta[j] += sign_j * near * steps[j]
            both = np.asarray(edit_features(theta), dtype=float) - base
            cross[:, 4 * q + k] = ((both - near_changes[(i, sign_i)] - near_changes[(j, sign_j)])
                                   / (sign_i * near * steps[i] * sign_j * near * steps[j]))
    return Response(base=base, up=slopes[1.0], down=slopes[-1.0], up_curvature=curvatures[1.0],
                    down_curvature=curvatures[-1.0], identity=identity, with_pace=with_pace,
                    pairs=pairs, cross=cross if len(pairs) else None)


def relative_target(baseline_mean: np.ndarray, generated: np.ndarray,
                    reference: np.ndarray) -> np.ndarray:
    """(F,) the features the edit aims at: the baseline's mean plus the generator's change
    from the PAD the baseline shows (``reference``, its features) to the target
    (``generated``)."""
    return (np.asarray(baseline_mean, dtype=float) + np.asarray(generated, dtype=float)
            - np.asarray(reference, dtype=float))


def fit_response(target: np.ndarray, response: Response, scale: np.ndarray,
                 lower: Sequence[float], upper: Sequence[float],
                 config: ResponseConfig = ResponseConfig(),
                 centre: np.ndarray | None = None) -> np.ndarray:
    """(P,) parameters within [``lower``, ``upper``] whose modelled features come closest
    to ``target`` (F,) in units of ``scale`` (F,), with the ridge of ``config``.

    With ``centre`` (F,) (the generator's training mean), each feature is compared in
    standard scores z = (f - centre) / scale saturated at ``config.z_limit`` (L tanh(z / L)):
    a feature the target or the edit takes beyond a few standard deviations of the
    training clips counts no more than at that limit, so one that no rule can bring there
    (a head lowered further than any actor's) does not outweigh the rest.

    Bounded Powell (SciPy) from the start below (or that start, where Powell ends worse).  A
    target equal to ``response.base`` gives the identity.
    """
    from scipy.optimize import minimize

    scale = np.maximum(np.asarray(scale, dtype=float), 1e-12)
    target = np.asarray(target, dtype=float)
    wanted = (target - response.base) / scale
    identity = response.identity
    steps = config.steps(identity.shape[0] - (2 if response.with_pace else 0), response.with_pace)
    lower, upper = reachable_bounds(lower, upper, response, config)
    if np.allclose(wanted, 0.0):
        return identity.copy()
    ridge = math.sqrt(config.ridge) / steps
    # The model in standard scores, one matrix: z(theta) = z0 + M response.terms(theta).
    model = response.matrix() / scale[:, None]
    error = _feature_error(response.base, target, scale, centre, config.z_limit)

    def objective(theta: np.ndarray) -> float:
        r = error(model @ response.terms(theta))
        penalty = ridge * (theta - identity)
        return float(r @ r + penalty @ penalty)

    # Powell searches one direction at a time, so it cannot cross a parameter's flat side:
    # g2 straightening an already straight back changes nothing above the identity, and a
    # fit started there stays there while slumping (below) is what the target asks (the
    # neutral walk to Sad stopped at c2 = 1.6, far from its target).  So Powell starts from
    # the averaged slopes' answer improved by a grid search of each parameter's whole range
    # (_swept), and tightly converged: the answer is the same for the same motion turned
    # another way (the features' rounding differs).
    start = _swept(objective, _averaged_start(response, scale, wanted, ridge, lower, upper),
                   lower, upper)
    result = minimize(objective, x0=start, method="Powell", bounds=list(zip(lower, upper)),
                      options={"xtol": 1e-5, "ftol": 1e-10})
    best = np.clip(result.x, lower, upper)
    return best if objective(best) <= objective(start) else start


def reachable_bounds(lower, upper, response: Response,
                     config: ResponseConfig = ResponseConfig()) -> tuple[np.ndarray, np.ndarray]:
    """(P,), (P,) ``lower`` and ``upper`` narrowed to the farthest probes, two steps either
    side of the identity: the model is never extrapolated (a rule that saturates, as g2's
    straightening does at c2 = 1.5, would be read as going on)."""
    identity = response.identity
    reach = 2.0 * config.steps(identity.shape[0] - (2 if response.with_pace else 0), response.with_pace)
    return (np.maximum(np.asarray(lower, dtype=float), identity - reach),
            np.minimum(np.asarray(upper, dtype=float), identity + reach))


def _feature_error(reference: np.ndarray, target: np.ndarray, scale: np.ndarray,
                   centre: np.ndarray | None, limit: float | None) -> Callable[[np.ndarray], np.ndarray]:
    """``error(change)`` (F,): the error against ``target`` (F,) of the features
    ``reference`` + ``change`` * ``scale`` (``change`` in units of ``scale``), saturated at
    ``limit`` standard scores about ``centre`` (plain where either is None)."""
    wanted = (target - reference) / scale
    if centre is None or limit is None:
        return lambda change: change - wanted
    z0 = (reference - np.asarray(centre, dtype=float)) / scale
    goal = limit * np.tanh((z0 + wanted) / limit)
    return lambda change: limit * np.tanh((z0 + change) / limit) - goal


def measured_objective(features: np.ndarray, theta: np.ndarray, target: np.ndarray,
                       scale: np.ndarray, with_pace: bool, config: ResponseConfig = ResponseConfig(),
                       centre: np.ndarray | None = None) -> float:
    """:func:`fit_response`'s objective for features (F,) *measured* on an edit with the
    parameters ``theta`` (P,; pace first when ``with_pace``), instead of modelled by the
    response: the squared feature errors against ``target`` (F,) in units of ``scale`` (F,)
    (saturated at ``config.z_limit`` standard scores about ``centre``, as the fit), plus its
    ridge on ``theta`` - identity in probe steps.  ``scripts/synthesis_ceiling.py`` minimises
    it over real edits to show what a fit that sees the edit itself would reach."""
    scale = np.maximum(np.asarray(scale, dtype=float), 1e-12)
    features, target = np.asarray(features, dtype=float), np.asarray(target, dtype=float)
    error = _feature_error(features, target, scale, centre, config.z_limit)(np.zeros_like(features))
    theta = np.asarray(theta, dtype=float)
    count = theta.shape[0] - (len(PACE_PARAMETERS) if with_pace else 0)
    penalty = math.sqrt(config.ridge) / config.steps(count, with_pace) * (theta - identity_theta(count, with_pace))
    return float(error @ error + penalty @ penalty)


def _swept(objective: Callable[[np.ndarray], float], theta: np.ndarray, lower: np.ndarray,
           upper: np.ndarray, points: int = 9, sweeps: int = 2) -> np.ndarray:
    """``theta`` (P,) improved one parameter at a time over a grid of ``points`` values
    from its lower to its upper bound, ``sweeps`` times: a coordinate search that, unlike a
    line search, looks past a flat side to the other side of the identity."""
    theta = np.array(theta, dtype=float)
    best = objective(theta)
    for _ in range(sweeps):
        for i in range(theta.shape[0]):
            trial = theta.copy()
            for value in np.linspace(lower[i], upper[i], points):
                trial[i] = value
                score = objective(trial)
                if score < best:
                    best, theta[i] = score, value
    return theta


def _averaged_start(response: Response, scale: np.ndarray, wanted: np.ndarray,
                    ridge: np.ndarray, lower: np.ndarray, upper: np.ndarray) -> np.ndarray:
    """(P,) the bounded linear least-squares answer of the averaged up and down slopes."""
    from scipy.optimize import lsq_linear

    identity = response.identity
    mean_slope = 0.5 * (response.up + response.down) / scale[:, None]
    system = np.vstack([mean_slope, np.diag(ridge)])
    rhs = np.concatenate([wanted + mean_slope @ identity, ridge * identity])
    return np.clip(lsq_linear(system, rhs, bounds=(lower, upper)).x, lower, upper)
