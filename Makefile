# The two commands a newcomer needs: `make demo` and `make test` (and `make report`, `make bench`).
PYTHON ?= python3
VENV := .venv
PY := $(VENV)/bin/python
comma := ,
# Let Python cache compiled modules even where the environment says not to (this machine's does):
# otherwise every test worker and every emulator process a test starts compiles the tree again,
# a third of the quick suite's CPU time (`pytest -m "not slow"`: 184 CPU s without, 130 with).
unexport PYTHONDONTWRITEBYTECODE

# $(VENV)/.installed-EXTRAS: the venv with the package and those extras ('+' between them).
# Re-installs only when the project's metadata changed, so a second `make test` is quick.
STAMP := $(VENV)/.installed-test
REPORT_STAMP := $(VENV)/.installed-test+report
BENCH_STAMP := $(VENV)/.installed-test+bench

.PHONY: demo test lint generate clean bench report firmware fuzz cframe

$(VENV)/.installed-%: pyproject.toml
	test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip
	$(PY) -m pip install --quiet -e '.[$(subst +,$(comma),$*)]'
	touch $@

# The embedded emulator runs the C firmware (native): build its host library first, so the UI
# does not wait for a first build.
demo: $(STAMP) cframe
	$(FIRMWARE_MAKE) build/host/libgyrobot.so
	$(VENV)/bin/groundstation

# The C firmware (firmware/Makefile): the host library, the C vector test and fuzz harnesses,
# and the LPC2294 image with its size report. The toolchain is the ziglang package in the venv.
# Two compiles at a time (the machine's two cores): a fresh build, part of a first `make test`,
# took 9 s one at a time.
FIRMWARE_MAKE = $(MAKE) -j2 -C firmware PY=$(abspath $(PY))

firmware: $(STAMP)
	$(FIRMWARE_MAKE) all

# Ten million inputs through the C decoder under UBSan (and ASan where a system gcc or clang
# is present), a million of them cross-checked against the Python decoder.
fuzz: firmware
	$(PY) -m protocol cfuzz --runs 10000000 --cross-check 1000000

# The frame encoder and the decoder's loop in C (protocol/_cframe.c over firmware/protocol/),
# built in place by ziglang's clang; without it protocol.framing runs its pure-Python path.
# Also the arm emulator's C fast path (firmware_emulator/arm/_fastmmio.c; optional the same way).
cframe: $(STAMP)
	$(PY) -m protocol.cbuild
	$(PY) -c 'import sys; from firmware_emulator.arm.cbuild import main; sys.exit(main())'

test: $(STAMP) firmware cframe
	$(PY) -m ruff check .
	$(PY) -m protocol check
	$(PY) -m pytest -q

lint: $(STAMP)
	$(PY) -m ruff check .

# Regenerate the SPEC.md tables, protocol/vectors.json and the firmware's C protocol code
# (firmware/protocol/generated/, firmware/tests/generated/) from the message table, and the
# core's constant tables (firmware/core/sin_table.*) from the Python model.
generate: $(STAMP)
	$(PY) -m protocol generate
	$(PY) -m firmware_emulator.firmware.ctables

# Rerun the paper's experiments through the whole stack: reports/paper.md, figures, runs.csv.
report: $(REPORT_STAMP)
	$(VENV)/bin/groundstation reproduce --out reports/

# Performance figures against peers measured in the same run -> benchmarks/RESULTS.md.
bench: $(BENCH_STAMP) cframe
	$(PY) -m benchmarks

clean:
	rm -rf $(VENV) .pytest_cache firmware/build protocol/_cframe*.so firmware_emulator/arm/_fastmmio.so
