"""Ensembles and parameter sweeps of a case, run on Dask (docs/ensembles.md).

* plan.py: the members (seed, swept values, run directory) of an ensemble or a sweep;
* member.py: the Dask task that runs one member as an `mpsfloe run` process and
  returns its small record (modes, wall time, exit status);
* stats.py: mode probabilities with Wilson intervals, members.csv and ensemble.json;
* pictures.py: ensemble.html with its pictures;
* driver.py: the cluster, the tasks, the progress bar and a clean Ctrl-C.
"""
