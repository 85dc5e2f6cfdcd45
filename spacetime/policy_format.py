"""The ``spacetime_ppo`` policy format of run files (thesis Listing 5.4), registered with
:mod:`eemc.sim.policy_run`.

Importing this module registers the format.  :data:`eemc.sim.policy_run.PLUGINS` names
it, so the first run file that names ``"spacetime_ppo"`` imports it wherever the file
is played (``python -m eemc play RUN.json``, the application, the study) and
:mod:`eemc` imports no code of :mod:`spacetime`.  A policy is loaded by
:func:`spacetime.character.load_spacetime_policy`, stepped by
:class:`spacetime.character.SpacetimeCharacter` and an episode played by
:func:`spacetime.runner.play_policy_run`.
"""
from __future__ import annotations

from eemc.sim import policy_run
from spacetime.character import load_spacetime_policy
from spacetime.runner import play_policy_run

POLICY_FORMAT = "spacetime_ppo"
"""The run file's ``"policy_format"``: a checkpoint folder of :mod:`spacetime.checkpoints`."""


def load(run: policy_run.RunFile):
    """The run's :class:`~spacetime.character.SpacetimePolicy` and the motion it imitates."""
    policy = load_spacetime_policy(run)
    policy_run.check_reference_loops(policy.reference, run.motion_path)
    return policy, policy.reference


def make_character(run: policy_run.RunFile, policy, reference, client: int, ground: int, *,
                   show: bool):
    """The policy stepping its own environment; with ``show`` posed in ``client`` too."""
    return policy.character(display_client=client if show else None)


policy_run.register_policy_format(policy_run.PolicyFormat(
    name=POLICY_FORMAT, what="converted policy folder (with manifest.json)",
    exists=policy_run.has_manifest, load=load, make_character=make_character,
    play=play_policy_run))
