"""Fleet-scale replay: ``roll-predictor survey`` runs a fleet's bags through the shipped core.

* :mod:`.discover`: the bags under the arguments, their names and fingerprints.
* :mod:`.job`: one bag through the fast path (:mod:`roll_predictor.bag.fast`), summarised.
* :mod:`.summary`: a bag's result from its steps (plain numpy).
* :mod:`.aggregate`: the fleet summary from the bags' results (plain Python).
* :mod:`.store`: per-bag results on disk, written as they arrive (resume).
* :mod:`.distribute`: the jobs on ``dask.distributed`` (the only module importing Dask).
* :mod:`.report`: tables (CSV, Parquet), figures and the static HTML page.
* :mod:`.runner`: all of it for the ``survey`` subcommand.
"""
