"""Emotionally expressive motion synthesis (thesis §4.3, §5.5-5.6).

Modules: :mod:`eemc.synthesis.ik` (the inverse kinematics solver, a headless
PyBullet instance, thesis §4.3.3 and §5.6).
"""
