# Two entry points for a fresh Debian 12 machine with Rust:
#   make demo   runs obsdet on the bundled real Kinect frame
#   make test   runs the whole test suite
# Both first install the Debian packages the build and the GPU tests need.

DEBIAN_PACKAGES := libshaderc-dev glslang-dev spirv-tools \
                   libvulkan1 mesa-vulkan-drivers vulkan-validationlayers vulkan-tools \
                   fonts-dejavu-core python3 python3-venv pkg-config binutils g++
SUDO := $(shell [ "$$(id -u)" = 0 ] || echo sudo)
CARGO ?= cargo

# The ROS 2 bag tests check obsdet against the Python rosbags package, and
# bench --peer patchwork runs Patchwork++ (pypatchworkpp): neither written
# here, both installed from PyPI into target/ros-venv.
VENV := target/ros-venv
PEERS := rosbags==0.11.9 pypatchworkpp==1.4.1

# make install PREFIX=… puts the C API where a robot's build finds it:
# include/obsdet.h, lib/libobsdet.so.X.Y.Z with its SONAME link
# libobsdet.so.X and libobsdet.so, lib/libobsdet.a, lib/pkgconfig/obsdet.pc.
PREFIX ?= /usr/local
LIBDIR ?= $(PREFIX)/lib
VERSION := $(shell sed -n 's/^version = "\(.*\)"/\1/p' Cargo.toml | head -n 1)
MAJOR := $(firstword $(subst ., ,$(VERSION)))

.PHONY: deps demo test bench venv install install-check
deps:
	@missing=$$(for p in $(DEBIAN_PACKAGES); do dpkg -s $$p >/dev/null 2>&1 || echo $$p; done); \
	if [ -n "$$missing" ]; then \
	  echo "installing Debian packages: $$missing"; \
	  $(SUDO) apt-get update -qq && \
	  DEBIAN_FRONTEND=noninteractive $(SUDO) apt-get install -y -qq --no-install-recommends $$missing; \
	fi

venv: deps
	@[ -x $(VENV)/bin/python ] && $(VENV)/bin/python -c "import rosbags, pypatchworkpp" 2>/dev/null || { \
	  python3 -m venv $(VENV) && $(VENV)/bin/pip install --quiet $(PEERS); }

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
	$(MAKE) --no-print-directory install-check
	$(CARGO) build --release --benches --quiet
	$(CPU_ONLY) $(CARGO) test --release --no-default-features --features cli
	$(CPU_ONLY) $(CARGO) build --release --no-default-features --lib --quiet

bench: deps
	$(CARGO) bench

install:
	$(CARGO) build --release --lib --quiet
	install -d $(DESTDIR)$(PREFIX)/include $(DESTDIR)$(LIBDIR)/pkgconfig
	install -m 644 include/obsdet.h $(DESTDIR)$(PREFIX)/include/obsdet.h
	install -m 755 target/release/libobsdet.so $(DESTDIR)$(LIBDIR)/libobsdet.so.$(VERSION)
	ln -sf libobsdet.so.$(VERSION) $(DESTDIR)$(LIBDIR)/libobsdet.so.$(MAJOR)
	ln -sf libobsdet.so.$(MAJOR) $(DESTDIR)$(LIBDIR)/libobsdet.so
	install -m 644 target/release/libobsdet.a $(DESTDIR)$(LIBDIR)/libobsdet.a
	sed -e 's|@PREFIX@|$(PREFIX)|' -e 's|@LIBDIR@|$(LIBDIR)|' -e 's|@VERSION@|$(VERSION)|' \
	  obsdet.pc.in > $(DESTDIR)$(LIBDIR)/pkgconfig/obsdet.pc

# Installs into a temporary prefix, then builds the C example from what
# pkg-config says, against the shared and the static library, and runs both
# on the bundled frame (the shared one found by its SONAME).
install-check:
	@set -e; tmp=$$(mktemp -d); trap 'rm -rf "$$tmp"' EXIT; \
	$(MAKE) --no-print-directory install PREFIX=$$tmp >/dev/null; \
	export PKG_CONFIG_PATH=$$tmp/lib/pkgconfig; \
	readelf -d $$tmp/lib/libobsdet.so | grep -q 'soname: \[libobsdet.so.$(MAJOR)\]'; \
	cc -std=c99 -Wall -Werror examples/detect_depth.c $$(pkg-config --cflags --libs obsdet) \
	  -Wl,-rpath,$$tmp/lib -o $$tmp/shared; \
	cc -std=c99 -Wall -Werror examples/detect_depth.c $$(pkg-config --cflags obsdet) $$tmp/lib/libobsdet.a \
	  $$(pkg-config --static --libs-only-l obsdet | sed 's/-lobsdet//') -o $$tmp/static; \
	ldd $$tmp/shared | grep -q "libobsdet.so.$(MAJOR) => $$tmp/lib/"; \
	! ldd $$tmp/static | grep -q libobsdet; \
	$(CARGO) run --release --quiet --example raw_depth -- data/milk_cartoon_depth_mm.png $$tmp/depth.raw; \
	for kind in shared static; do \
	  $$tmp/$$kind 640 480 $$tmp/depth.raw 1000 525 525 319.5 239.5 cpu $$tmp/$$kind.mask >$$tmp/$$kind.log; \
	done; \
	cmp $$tmp/shared.mask $$tmp/static.mask; \
	echo "install-check: obsdet $(VERSION) installed, found by pkg-config, shared (SONAME libobsdet.so.$(MAJOR)) and static builds agree"
