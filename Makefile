# Build / test entry points of roll_predictor.  Everything runs from the project venv .venv/.
PYTHON ?= python3
VENV   := .venv
VPY    := $(VENV)/bin/python
REQ_STAMP := $(VENV)/.requirements.stamp
STAMP  := $(VENV)/.stamp

# ROS environment for tests and the demo.  The ROS wheels' .pth hook re-executes the
# interpreter with LD_LIBRARY_PATH set; AMENT_PREFIX_PATH makes the wheels' ament index
# ($(VENV)/share) visible to ament_index_python lookups.
export AMENT_PREFIX_PATH := $(abspath $(VENV))$(if $(AMENT_PREFIX_PATH),:$(AMENT_PREFIX_PATH))
export ROS_AUTOMATIC_DISCOVERY_RANGE ?= LOCALHOST
export MPLBACKEND ?= Agg
export OPENBLAS_NUM_THREADS ?= 1

.PHONY: venv test demo lint bench clean

venv: $(STAMP)

# Full rebuild when the requirements change (no stale packages survive) ...
$(REQ_STAMP): requirements.txt
	rm -rf $(VENV)
	$(PYTHON) -m venv $(VENV)
	$(VPY) -m pip install -q -r requirements.txt
	touch $@

# ... only the editable install of roll_predictor itself when the package metadata changes.
$(STAMP): $(REQ_STAMP) setup.py setup.cfg package.xml
	$(VPY) -m pip install -q --no-deps --no-build-isolation -e .
	touch $@

test: $(STAMP)
	$(VPY) -m pytest -q test

# The main job: the paper's loaded truck on the 80 km/h lane change and the fishhook, simulated
# into bags and evaluated through the node (real DDS, sim time); metrics table and plots.
DEMO_BAGS := out/demo/lane_change_80.mcap out/demo/fishhook.mcap
demo: $(STAMP)
	rm -rf $(DEMO_BAGS)
	$(VPY) -m roll_predictor simulate lane_change_80 --preset paper_loaded -o out/demo/lane_change_80.mcap
	$(VPY) -m roll_predictor simulate fishhook --preset paper_loaded -o out/demo/fishhook.mcap
	$(VPY) -m roll_predictor analyze --preset paper_loaded --plot out/demo/analysis \
	  > out/demo/analysis.txt && echo "wrote out/demo/analysis.txt and out/demo/analysis/*.png"
	$(VPY) -m roll_predictor evaluate $(DEMO_BAGS) --out out/demo

lint: $(STAMP)
	$(VENV)/bin/ruff check roll_predictor test benchmarks setup.py

bench: $(STAMP)
	@set -e; for f in benchmarks/*.py; do \
	  [ -e "$$f" ] || continue; \
	  echo "== $$f"; $(VPY) "$$f"; \
	done

clean:
	rm -rf $(VENV) build install log out .pytest_cache .ruff_cache *.egg-info
	find . -name __pycache__ -type d -prune -not -path './.git/*' -exec rm -rf {} +
