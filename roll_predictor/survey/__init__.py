"""Fleet-scale replay: ``roll-predictor survey`` runs a fleet's bags through the shipped core.

* :mod:`.discover`: the bags under the arguments, their names and fingerprints.
* :mod:`.job`: one bag through the fast path (:mod:`roll_predictor.bag.fast`), summarised.
* :mod:`.summary`: a bag's result from its steps (plain numpy).
* :mod:`.aggregate`: the fleet summary from the bags' results (plain Python).
* :mod:`.store`: per-bag results on disk, written as they arrive (resume).
* :mod:`.distribute`: the jobs on ``dask.distributed`` (the only module importing Dask).
* :mod:`.report`: tables (CSV, Parquet), figures and the static HTML page.
* :mod:`.runner`: all of it for the ``survey`` subcommand.

May import: roll_predictor.model, roll_predictor.estimation, roll_predictor.learning,
roll_predictor.prediction, roll_predictor.ranges, roll_predictor.pipeline,
roll_predictor.configs, roll_predictor.params, roll_predictor.offline,
roll_predictor.message_values, roll_predictor.bag, roll_predictor.plant, roll_predictor.plots
"""
