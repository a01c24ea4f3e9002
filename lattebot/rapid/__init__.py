"""RAPID MultiMove export of a planned two-arm job for ABB YuMi (IRB 14000); see docs/rapid.md.

build (trajectory -> program), program (values, module text, timing), grammar (Lark parser of the
emitted subset), lint, roundtrip (round trip, replay interpolation, deviation, limit and clearance
checks), export (all of it, then atomic writes). Imports robot and motion only; the MuJoCo replay
lives in :mod:`lattebot.sim.replay`, the command in :mod:`lattebot.rapid_command`.
"""
