# Set-up and the two entry commands. `make train` and `make test` each create .venv on first use.
PYTHON ?= python3
VENV   := .venv
PY     := $(VENV)/bin/python
STAMP  := $(VENV)/.installed
TORCH  := torch==2.13.0
# make TORCH_INDEX=https://download.pytorch.org/whl/cpu: PyTorch's CPU wheel where pip's index gives a CUDA
# build (read when the venv is installed; make clean-venv first to change an existing one)
TORCH_INDEX ?=

.PHONY: install train test test-slow bench clean-venv libusb

install: $(STAMP)

train: $(STAMP)
	$(PY) -m zoo.train $(ARGS)

test: $(STAMP)
	$(PY) -m pytest -q $(ARGS)

test-slow: $(STAMP)
	$(PY) -m pytest -q -m slow $(ARGS)

bench: $(STAMP)
	$(PY) -m zoo.bench $(ARGS)

# Open3D's wheel links against libusb-1.0; install it as root, else say how.
libusb:
	@if ! ldconfig -p 2>/dev/null | grep -q 'libusb-1.0.so.0'; then \
	  if [ "$$(id -u)" = "0" ]; then \
	    echo "installing libusb-1.0-0 (needed by Open3D)"; \
	    apt-get update -qq && apt-get install -y -qq libusb-1.0-0; \
	  else \
	    echo "Open3D needs the system library libusb-1.0-0. Run:  sudo apt-get update && sudo apt-get install -y libusb-1.0-0"; \
	    exit 1; \
	  fi; \
	fi

$(STAMP): pyproject.toml | libusb
	test -d $(VENV) || $(PYTHON) -m venv $(VENV)
	$(PY) -m pip install -q --upgrade pip
	$(PY) -m pip install -q $(if $(TORCH_INDEX),--index-url $(TORCH_INDEX)) $(TORCH)
	$(PY) -m pip install -q -e '.[dev,export,cluster]'
	touch $(STAMP)

clean-venv:
	rm -rf $(VENV)
