# Two entry points for a fresh Debian 12 machine with Rust:
#   make demo   runs obsdet on the bundled real Kinect frame
#   make test   runs the whole test suite
# Both first install the Debian packages the build and the GPU tests need.

DEBIAN_PACKAGES := libshaderc-dev glslang-dev spirv-tools \
                   libvulkan1 mesa-vulkan-drivers vulkan-validationlayers vulkan-tools \
                   fonts-dejavu-core python3 python3-venv
SUDO := $(shell [ "$$(id -u)" = 0 ] || echo sudo)
CARGO ?= cargo

# The ROS 2 bag tests check obsdet against the Python rosbags package (not
# written here), installed from PyPI into target/ros-venv.
VENV := target/ros-venv
ROSBAGS := rosbags==0.11.9

.PHONY: deps demo test bench venv
deps:
	@missing=$$(for p in $(DEBIAN_PACKAGES); do dpkg -s $$p >/dev/null 2>&1 || echo $$p; done); \
	if [ -n "$$missing" ]; then \
	  echo "installing Debian packages: $$missing"; \
	  $(SUDO) apt-get update -qq && \
	  DEBIAN_FRONTEND=noninteractive $(SUDO) apt-get install -y -qq --no-install-recommends $$missing; \
	fi

venv: deps
	@[ -x $(VENV)/bin/python ] && $(VENV)/bin/python -c "import rosbags" 2>/dev/null || { \
	  python3 -m venv $(VENV) && $(VENV)/bin/pip install --quiet $(ROSBAGS); }

demo: deps
	$(CARGO) run --release --quiet -- demo

# Both configurations: the default (Vulkan and the CLI), then the CPU-only
# build a robot without a GPU or shaderc links (--no-default-features), its
# CLI and tests included, and the bare library without the CLI's crates.
# The CPU-only build has its own target folder: cargo would otherwise leave
# its libobsdet.so in target/release, where the C example links.
CPU_ONLY := CARGO_TARGET_DIR=target/cpu-only
test: deps venv
	$(CARGO) test --release
	$(CARGO) build --release --benches --quiet
	$(CPU_ONLY) $(CARGO) test --release --no-default-features --features cli
	$(CPU_ONLY) $(CARGO) build --release --no-default-features --lib --quiet

bench: deps
	$(CARGO) bench
