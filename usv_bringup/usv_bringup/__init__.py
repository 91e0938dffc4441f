"""Bring-up of the lake-cleaning USV: the node graph of a run (stack), its launcher and launch
actions, the simulated-mission runner (``scripts/mission.sh``) and the offline evaluation of
recorded runs (``scripts/evaluate.sh``).
"""
