"""Evaluation suite: every policy on the same cases and physics, beside the paper's numbers.

Command line (also ``aeroassist-eval``)::

    python -m eval                      # default suite: the 8 paper cases -> results/
    python -m eval case --task pullup --entry-altitude-km 85 --entry-velocity-mps 8100 \\
        --entry-fpa-rad -0.025          # any entry condition
    python -m eval dispersion --task pullup --n 1000 --seed 0   # Monte Carlo

Modules (the paper's cases and the rollouts live in the env layer, :mod:`aeroassist_env.cases`
and :mod:`aeroassist_env.rollout`, so that every layer may use them): :mod:`eval.suite`
(per-policy evaluation with failure isolation), :mod:`eval.report` (results.json and the run's
files), :mod:`eval.tables` (Markdown, CSV, terminal summary), :mod:`eval.figures` (Figs. 2-7
analogues), :mod:`eval.atomic` (atomic files and whole-run directories), :mod:`eval.schema`
(the results.json contract), :mod:`eval.dispersion` (Monte Carlo), :mod:`eval.envelope`
(random envelope entries), :mod:`eval.reproduce` (the laws' Tables 1-2).
"""
