# Two commands on a fresh machine (Python 3.11 + pip):
#   make demo   set up .venv, install mkmquad, run the main job on a bundled sample
#   make test   set up .venv, install mkmquad with its test extras (and Dask), run the whole suite
PYTHON ?= python3
VENV   ?= .venv
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.installed
DEMO   ?= sample_motions/dog_trot.bvh
OUT    ?= demo_out

.PHONY: demo test bench bench-peers clean setup

setup: $(STAMP)

$(STAMP): pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -e '.[test,fbx,dask,video]'
	touch $(STAMP)

# The main job on the bundled sample: map the rig, detect supports and pattern, encode to
# S4D, decode onto a dog twice the size, analyse the gait and chart the footfalls.
demo: $(STAMP)
	mkdir -p $(OUT)
	$(BIN)/mkmquad info $(DEMO)
	$(BIN)/mkmquad detect-supports $(DEMO) -o $(OUT)/supports.json
	$(BIN)/mkmquad encode $(DEMO) -o $(OUT)/demo.s4d
	$(BIN)/mkmquad inspect $(OUT)/demo.s4d
	$(BIN)/mkmquad decode $(OUT)/demo.s4d -o $(OUT)/demo_x2.bvh --scale 2
	$(BIN)/mkmquad gait $(DEMO)
	$(BIN)/mkmquad plot-gait $(DEMO) -o $(OUT)/footfalls.png --curves
	$(BIN)/mkmquad render $(DEMO) -o $(OUT)/preview.gif --size 480x270
	@echo "demo outputs in $(OUT)/: supports.json demo.s4d demo_x2.bvh footfalls.png"
	$(BIN)/mkmquad animate sample_motions/scenes/dog_hill.toml -o $(OUT)/dog_hill
	$(BIN)/mkmquad animate sample_motions/scenes/herd.toml -o $(OUT)/herd --format npz
	$(BIN)/mkmquad render $(OUT)/dog_hill -o $(OUT)/dog_hill.gif --size 480x270 --frames 120:480
	@echo "animate outputs in $(OUT)/dog_hill/ (rex.bvh, summary.json; dog_hill.gif) and $(OUT)/herd/ (herd.npz, summary.json)"

test: $(STAMP)
	$(BIN)/python -m pytest

# Benchmarks (numbers copied to README.md); peers of the BVH import benchmark install into
# their own virtualenv, see bench/README.md.
bench: $(STAMP)
	$(BIN)/python bench/supports_accuracy.py
	$(BIN)/python bench/encode_decode.py
	$(BIN)/python bench/import_bvh.py
	$(BIN)/python bench/batch.py

# The Python peers of bench/import_bvh.py, in their own virtualenv (fairmotion pins an old
# torch it does not need for BVH, hence --no-deps).
PEERS ?= /tmp/mkmquad-bench-venv
bench-peers:
	$(PYTHON) -m venv $(PEERS)
	$(PEERS)/bin/pip install --quiet -r bench/requirements-peers.txt
	$(PEERS)/bin/pip install --quiet --no-deps fairmotion
	$(PEERS)/bin/pip install --quiet -e .

clean:
	rm -rf $(VENV) $(OUT) .pytest_cache
