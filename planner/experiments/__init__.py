"""Reproduce the paper's experiments: Tables 3-5, statistics, figures, parameter sweeps.

Modules:

* :mod:`~planner.experiments.runner`: picklable run tasks, per-run seeds, the run function;
* :mod:`~planner.experiments.executors`: in-process, local process pool and Dask executors;
* :mod:`~planner.experiments.stats`: mean/best/worst/std, relative change, Mann-Whitney U;
* :mod:`~planner.experiments.functions` and :mod:`~planner.experiments.acor`: Table 3
  (Sphere, Alpine; ACO_R and its improved variant);
* :mod:`~planner.experiments.bench`, :mod:`~planner.experiments.sweep`,
  :mod:`~planner.experiments.results`: the ``bench``, ``sweep`` and ``results`` commands;
* :mod:`~planner.experiments.report` and :mod:`~planner.experiments.figures`: CSV, Markdown, PNG.

Nothing here imports the web front end; matplotlib, tqdm and dask (the
``bench`` extra) are imported only inside the functions that need them.
"""
