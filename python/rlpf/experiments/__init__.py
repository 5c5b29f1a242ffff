"""The paper's experiments, one module per figure, each returning its data and drawing its figure.

- :mod:`~rlpf.experiments.figure1`: one RLPF run on the 1-D function (Figure 1).
- :mod:`~rlpf.experiments.figure2`: RLPF vs GRS on the 1-D function, 50 runs × 100 trials.
- :mod:`~rlpf.experiments.figure3`: RLPF on eq. (2), 2000 trials, alternatives on a
  100 × 100 grid; also the GRS reference row.
- :mod:`~rlpf.experiments.figure4`: PoWER with 25 random restarts × 80 trials on eq. (2).
- :mod:`~rlpf.experiments.sensitivity`: a sweep over ε0, λ, g (and PoWER's σ0).
- :mod:`~rlpf.experiments.report` and :mod:`~rlpf.experiments.reproduce`: the table of
  claims and ``rlpf reproduce``.
- :mod:`~rlpf.experiments.alternatives`, :mod:`~rlpf.experiments.trials`,
  :mod:`~rlpf.experiments.stats` and :mod:`~rlpf.experiments.plotting`: tiles and
  alternatives, the optimisers and their trial loop, statistics, figure helpers.

Each ``run(...)`` uses numpy only; ``plot(...)`` needs matplotlib (the
``reproduce`` extra) and draws on the Agg backend.

>>> from rlpf.experiments import figure2
>>> result = figure2.run(runs=3)
>>> result.late_reward("rlpf").n
3
"""
