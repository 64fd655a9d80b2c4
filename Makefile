# libgran: one plain Makefile. Version comes from include/gran.h.
#   make            static and shared libraries in lib/
#   make check      build and run every test
#   make memcheck   the C tests under Valgrind (any error or leak fails)
#   make sanitize   the C tests built with AddressSanitizer and UBSan (any report fails)
#   make tsan       systems stepped in parallel threads, under ThreadSanitizer
#   make fuzz       libFuzzer targets, FUZZ_SECONDS each (default 60), with ASan and UBSan
#   make results    docs/results.md from the test suites' own output
#   make demo       pour a few thousand particles onto a rough bed
#   make examples   the hopper and drum examples
#   make bench      chute-flow benchmark
#   make soak       50 million particle-steps with a checkpoint and reload every 250 steps
#   make docs       Doxygen HTML (warnings are errors)
#   make install    PREFIX=/usr/local DESTDIR=  (C, and the Fortran module and library)
#   make install-python                          (the Python package, into PYTHON_SITE)
#   NATIVE=1        build for this CPU (-march=native)

VERSION_PART = $(shell sed -n 's/^\#define GRAN_VERSION_$(1) *\([0-9]*\).*/\1/p' include/gran.h)
MAJOR := $(call VERSION_PART,MAJOR)
MINOR := $(call VERSION_PART,MINOR)
PATCH := $(call VERSION_PART,PATCH)
VERSION := $(MAJOR).$(MINOR).$(PATCH)

PREFIX ?= /usr/local
DESTDIR ?=
LIBDIR ?= $(PREFIX)/lib
INCLUDEDIR ?= $(PREFIX)/include

CC ?= cc
CXX ?= c++
OPT ?= -O3
# -ffp-contract=off: no fused multiply-add, so results match LAMMPS's own arithmetic;
# -fno-math-errno: sqrt need not set errno (results are the same)
ARCH := $(if $(filter 1,$(NATIVE)),-march=native,)
CXXFLAGS ?= $(OPT) -g
CFLAGS ?= $(OPT) -g
GRAN_CXXFLAGS := -std=c++17 -fPIC -fvisibility=hidden -fvisibility-inlines-hidden \
    -ffp-contract=off -fno-math-errno -Wall -Wextra -Wshadow -Iinclude $(ARCH)
TEST_CFLAGS := -std=c99 -pedantic -Wall -Wextra -Werror -Iinclude -ffp-contract=off
# OpenMP threads within a system (gran_set_threads); OPENMP= builds without them.
OPENMP ?= -fopenmp
OPENMP_LIBS := $(if $(OPENMP),-lgomp,)
LDLIBS_CXX := -lstdc++ -lm $(OPENMP_LIBS)

SRCS := $(wildcard src/*.cpp)
OBJS := $(SRCS:src/%.cpp=build/obj/%.o)
STATIC := lib/libgran.a
SHARED := lib/libgran.so.$(VERSION)
SONAME := libgran.so.$(MAJOR)
RPATH := -Wl,-rpath,$(CURDIR)/lib

TESTS := $(patsubst tests/%.c,build/tests/%,$(wildcard tests/test_*.c))
TEST_SUPPORT := tests/support.h

.PHONY: all check memcheck sanitize tsan fuzz deps-fuzz soak results demo examples bench docs install clean deps-test deps-docs header-check symbols-check \
    python-check fortran-check cross-check isa-check install-python

all: $(STATIC) $(SHARED)

build/obj/%.o: src/%.cpp $(wildcard src/*.hpp) include/gran.h
	@mkdir -p $(dir $@)
	$(CXX) $(CXXFLAGS) $(GRAN_CXXFLAGS) $(OPENMP) -MMD -MP -c $< -o $@

# The vector-lane loops (src/lanes.cpp) vectorize only where the compiler may form
# values that a select then discards. That needs -fno-trapping-math; the loops hold off
# the caller's floating-point traps and flags while they run (see FloatingPointHeld).
build/obj/lanes.o build/sanitize/obj/lanes.o build/tsan/obj/lanes.o: GRAN_CXXFLAGS += -fno-trapping-math

$(STATIC): $(OBJS)
	@mkdir -p lib
	rm -f $@
	ar rcs $@ $^

$(SHARED): $(OBJS) src/gran.map
	@mkdir -p lib
	$(CXX) -shared -Wl,-soname,$(SONAME) -Wl,--no-undefined -Wl,--version-script,src/gran.map -o $@ $(OBJS) $(OPENMP) -lm
	ln -sf libgran.so.$(VERSION) lib/$(SONAME)
	ln -sf $(SONAME) lib/libgran.so

# ---- tests ------------------------------------------------------------------------
deps-test:
	@sh tools/ensure-packages.sh libcmocka-dev valgrind lammps gfortran python3-numpy \
	    python3-venv python3-setuptools python3-wheel

build/tests/%: tests/%.c $(TEST_SUPPORT) include/gran.h $(SHARED) | deps-test
	@mkdir -p $(dir $@)
	$(CC) $(CFLAGS) $(TEST_CFLAGS) -pthread $< -o $@ -Llib -lgran $(RPATH) -lcmocka -lm

# The out-of-memory suite links a replacement operator new that fails on demand.
build/tests/test_nomem: tests/test_nomem.c tests/nomem_hook.cpp $(TEST_SUPPORT) include/gran.h $(SHARED) | deps-test
	@mkdir -p $(dir $@)
	$(CXX) $(CXXFLAGS) -c tests/nomem_hook.cpp -o build/tests/nomem_hook.o
	$(CC) $(CFLAGS) $(TEST_CFLAGS) -pthread $< build/tests/nomem_hook.o -o $@ -Llib -lgran $(RPATH) -lcmocka -lstdc++ -lm

# The public header must compile as C99 -pedantic and as C++.
header-check: include/gran.h
	@mkdir -p build
	printf '#include "gran.h"\nint main(void) { return gran_version_number() < 0; }\n' > build/header_c.c
	$(CC) -std=c99 -pedantic -Wall -Wextra -Werror -Iinclude -c build/header_c.c -o build/header_c.o
	cp build/header_c.c build/header_cxx.cpp
	$(CXX) -std=c++11 -pedantic -Wall -Wextra -Werror -Iinclude -c build/header_cxx.cpp -o build/header_cxx.o

# Only gran_* symbols may be exported from the shared library.
symbols-check: $(SHARED)
	@bad=$$(nm -D --defined-only $(SHARED) | awk '{print $$3}' | grep -v '^gran_' | grep -v '^_init$$\|^_fini$$'); \
	if [ -n "$$bad" ]; then echo "non-gran symbols exported:"; echo "$$bad"; exit 1; fi; \
	echo "exported symbols: only gran_*"

check: all header-check symbols-check $(TESTS) python-check fortran-check cross-check isa-check examples
	@status=0; for t in $(TESTS); do echo "== $$t"; (cd build/tests && ./$$(basename $$t)) || status=1; done; exit $$status

# ---- the vector lanes on each instruction set -------------------------------------
# The library chooses its vector-lane loops (src/lanes.cpp) by the CPU it runs on. This
# builds them for one instruction set at a time, steps the same scenes with each, and
# requires the same checkpoint bytes from all, and from the library as it is built.
ISA_OBJS := $(filter-out build/obj/lanes.o,$(OBJS))
ISAS := baseline avx2 avx512f
ISA_FLAG = $(if $(filter baseline,$*),-DGRAN_LANES_BASELINE,-DGRAN_LANES_ISA='"$*"') \
    $(if $(filter avx512f,$*),-DGRAN_LANES_AVX512,)

build/isa/lanes-%.o: src/lanes.cpp $(wildcard src/*.hpp) include/gran.h
	@mkdir -p $(dir $@)
	$(CXX) $(CXXFLAGS) $(GRAN_CXXFLAGS) -fno-trapping-math $(OPENMP) $(ISA_FLAG) -c $< -o $@

build/isa/state-%: tests/isa/state.c build/isa/lanes-%.o $(ISA_OBJS)
	$(CC) $(CFLAGS) -std=c99 -Wall -Wextra -Werror -Iinclude $(if $(filter baseline,$*),,-DGRAN_LANES_ISA='"$*"') \
	    $< build/isa/lanes-$*.o $(ISA_OBJS) -o $@ $(LDLIBS_CXX)

build/isa/state: tests/isa/state.c $(STATIC)
	@mkdir -p $(dir $@)
	$(CC) $(CFLAGS) -std=c99 -Wall -Wextra -Werror -Iinclude $< -o $@ $(STATIC) $(LDLIBS_CXX)

ifeq ($(shell uname -m),x86_64)
isa-check: build/isa/state $(ISAS:%=build/isa/lanes-%.o) $(ISAS:%=build/isa/state-%)
	@echo "== vector lanes on each instruction set"
	@./build/isa/state > build/isa/library.out
	@for isa in $(ISAS); do ./build/isa/state-$$isa > build/isa/$$isa.out || exit 1; \
	  if [ ! -s build/isa/$$isa.out ]; then echo "$$isa: not on this CPU, skipped"; \
	  else cmp build/isa/library.out build/isa/$$isa.out && echo "$$isa: the library's bytes" || exit 1; fi; done
else
isa-check: build/isa/state
	@echo "== vector lanes: one instruction set on this CPU, nothing to compare"
endif

# ---- bindings ---------------------------------------------------------------------
# Python: the machine's python3 (NumPy or not) and Debian's, which has python3-numpy.
PYTHON ?= python3
SYSTEM_PYTHON ?= /usr/bin/python3
python-check: $(SHARED) | deps-test
	@echo "== Python binding, $(PYTHON)"
	$(PYTHON) -m unittest discover -s tests/python -v
	@echo "== Python binding, $(SYSTEM_PYTHON)"
	$(SYSTEM_PYTHON) -m unittest discover -s tests/python -v
	@echo "== pip install bindings/python, offline, into a fresh venv"
	rm -rf build/venv
	$(SYSTEM_PYTHON) -m venv --system-site-packages build/venv
	build/venv/bin/python -m pip install -q --no-build-isolation --no-deps --no-index bindings/python
	cd build && GRAN_LIBRARY=$(CURDIR)/$(SHARED) venv/bin/python -c \
	    'import gran, sys; sys.exit(gran.library_version() != "$(VERSION)")'
	@echo "pip-installed package imports and finds libgran $(VERSION)"
	rm -rf build/venv bindings/python/build bindings/python/*.egg-info

-include bindings/fortran/Makefile.inc

# The same pour in C, Fortran and Python ends in the same state, bit for bit.
cross-check: build/examples/pour build/examples/pour_fortran $(SHARED) | deps-test
	@echo "== examples in three languages"
	sh tests/cross/run.sh build/examples/pour build/examples/pour_fortran $(PYTHON) $(SYSTEM_PYTHON)

memcheck: all $(TESTS) fortran-memcheck
	@status=0; for t in $(TESTS); do echo "== valgrind $$t"; \
	  (cd build/tests && GRAN_TEST_QUICK=1 valgrind --error-exitcode=99 --leak-check=full \
	    --suppressions=$(CURDIR)/tests/valgrind.supp \
	    --show-leak-kinds=definite,indirect,possible --errors-for-leak-kinds=definite,indirect,possible \
	    -q ./$$(basename $$t)) || status=1; done; exit $$status

# Library and tests compiled together with AddressSanitizer and UndefinedBehaviorSanitizer;
# the first report stops the test and fails the target.
SANITIZE := -fsanitize=address,undefined -fno-sanitize-recover=all -fno-omit-frame-pointer
SAN_OBJS := $(SRCS:src/%.cpp=build/sanitize/obj/%.o)
# (not the out-of-memory suite: its allocator would stand in the sanitizers' way)
SAN_TESTS := $(patsubst build/tests/%,build/sanitize/tests/%,$(filter-out build/tests/test_nomem,$(TESTS)))

build/sanitize/obj/%.o: src/%.cpp $(wildcard src/*.hpp) include/gran.h
	@mkdir -p $(dir $@)
	$(CXX) -O1 -g $(SANITIZE) $(GRAN_CXXFLAGS) $(OPENMP) -c $< -o $@

build/sanitize/tests/%: tests/%.c $(TEST_SUPPORT) include/gran.h $(SAN_OBJS) | deps-test
	@mkdir -p $(dir $@)
	$(CC) -O1 -g $(SANITIZE) $(TEST_CFLAGS) -pthread $< $(SAN_OBJS) -o $@ -lcmocka $(LDLIBS_CXX)

sanitize: $(SAN_TESTS)
	@status=0; for t in $(SAN_TESTS); do echo "== sanitized $$t"; \
	  (cd build/sanitize/tests && GRAN_TEST_QUICK=1 ASAN_OPTIONS=detect_leaks=1:abort_on_error=1 \
	    UBSAN_OPTIONS=print_stacktrace=1 ./$$(basename $$t)) || status=1; done; exit $$status

# The threads suite with the library under ThreadSanitizer.
TSAN_OBJS := $(SRCS:src/%.cpp=build/tsan/obj/%.o)

build/tsan/obj/%.o: src/%.cpp $(wildcard src/*.hpp) include/gran.h
	@mkdir -p $(dir $@)
	$(CXX) -O1 -g -fsanitize=thread $(GRAN_CXXFLAGS) $(OPENMP) -c $< -o $@

build/tsan/test_threads: tests/test_threads.c $(TEST_SUPPORT) include/gran.h $(TSAN_OBJS) | deps-test
	@mkdir -p $(dir $@)
	$(CC) -O1 -g -fsanitize=thread $(TEST_CFLAGS) -pthread $< $(TSAN_OBJS) -o $@ -lcmocka $(LDLIBS_CXX)

tsan: build/tsan/test_threads
	TSAN_OPTIONS=halt_on_error=1:exitcode=66 ./build/tsan/test_threads

# Fuzzing with clang's libFuzzer: the library instrumented for coverage and built with
# ASan and UBSan; each target runs FUZZ_SECONDS from the committed seeds in fuzz/corpus/,
# and any crash, leak, sanitizer report or timeout fails (the input is left in build/fuzz).
FUZZ_SECONDS ?= 60
FUZZ_CXX ?= clang++
FUZZ_SAN := -fsanitize=address,undefined -fno-sanitize-recover=all
FUZZ_OBJS := $(SRCS:src/%.cpp=build/fuzz/obj/%.o)
FUZZ_TARGETS := $(patsubst fuzz/%.c,%,$(wildcard fuzz/*.c))

deps-fuzz:
	@sh tools/ensure-packages.sh clang libclang-rt-14-dev

build/fuzz/obj/%.o: src/%.cpp $(wildcard src/*.hpp) include/gran.h | deps-fuzz
	@mkdir -p $(dir $@)
	$(FUZZ_CXX) -O1 -g -fsanitize=fuzzer-no-link $(FUZZ_SAN) $(GRAN_CXXFLAGS) -Wno-unknown-pragmas -c $< -o $@

build/fuzz/%: fuzz/%.c include/gran.h $(FUZZ_OBJS) | deps-fuzz
	$(FUZZ_CXX) -O1 -g -fsanitize=fuzzer $(FUZZ_SAN) -Iinclude -x c $< -x none $(FUZZ_OBJS) -o $@ -lm

fuzz: $(addprefix build/fuzz/,$(FUZZ_TARGETS))
	@for t in $(FUZZ_TARGETS); do echo "== fuzz $$t, $(FUZZ_SECONDS) s"; mkdir -p build/fuzz/found-$$t; \
	  (cd build/fuzz && ./$$t -max_total_time=$(FUZZ_SECONDS) -timeout=20 -rss_limit_mb=2048 \
	    -print_final_stats=1 found-$$t ../../fuzz/corpus/$$t > $$t.log 2>&1); status=$$?; \
	  grep -E '^(Done|stat::number_of_executed_units|stat::new_units_added)' build/fuzz/$$t.log; \
	  if [ $$status -ne 0 ]; then tail -40 build/fuzz/$$t.log; exit 1; fi; done

# The measured values behind docs/results.md are the suites' own printed output.
results: $(TESTS)
	$(PYTHON) tools/results.py build/tests docs/results.md

# The instrumented objects are kept between runs.
.SECONDARY: $(SAN_OBJS) $(TSAN_OBJS) $(FUZZ_OBJS)

# ---- demo, bench ------------------------------------------------------------------
build/examples/pour: examples/c/pour.c include/gran.h $(SHARED)
	@mkdir -p $(dir $@)
	$(CC) $(CFLAGS) -std=c99 -Wall -Wextra -Iinclude $< -o $@ -Llib -lgran $(RPATH) -lm

demo: build/examples/pour
	./build/examples/pour

build/examples/hopper build/examples/drum: build/examples/%: examples/c/%.c include/gran.h $(SHARED)
	@mkdir -p $(dir $@)
	$(CC) $(CFLAGS) -std=c99 -pedantic -Wall -Wextra -Werror -Iinclude $< -o $@ -Llib -lgran $(RPATH) -lm

# The other C examples: a hopper discharging through an outlet, a rotating drum.
examples: build/examples/pour build/examples/hopper build/examples/drum build/examples/chute
	./build/examples/hopper
	./build/examples/drum
	cd build && ./examples/chute

build/bench/chute: bench/chute.c bench/common.h include/gran.h $(STATIC)
	@mkdir -p $(dir $@)
	$(CC) $(CFLAGS) $(ARCH) -std=c99 -Wall -Wextra -Iinclude $< -o $@ $(STATIC) $(LDLIBS_CXX)

build/bench/scaling: bench/scaling.c bench/common.h include/gran.h $(STATIC)
	@mkdir -p $(dir $@)
	$(CC) $(CFLAGS) $(ARCH) -std=c99 -Wall -Wextra -DGRAN_HAVE_THREADS -Iinclude $< -o $@ $(STATIC) $(LDLIBS_CXX)

build/bench/soak: bench/soak.c include/gran.h $(STATIC)
	@mkdir -p $(dir $@)
	$(CC) $(CFLAGS) $(ARCH) -std=c99 -Wall -Wextra -Iinclude $< -o $@ $(STATIC) $(LDLIBS_CXX)

soak: build/bench/soak
	./build/bench/soak

bench: build/bench/chute build/bench/scaling
	./build/bench/chute
	./build/bench/scaling

# ---- docs, install, clean ---------------------------------------------------------
deps-docs:
	@sh tools/ensure-packages.sh doxygen

docs: deps-docs
	@mkdir -p build/docs
	cd docs && ( cat Doxyfile; echo "PROJECT_NUMBER = $(VERSION)" ) | doxygen -

-include docs/figures/Makefile.inc

install: all fortran
	install -d $(DESTDIR)$(INCLUDEDIR) $(DESTDIR)$(LIBDIR)/pkgconfig
	install -m 644 include/gran.h $(DESTDIR)$(INCLUDEDIR)/gran.h
	install -m 644 $(STATIC) $(DESTDIR)$(LIBDIR)/libgran.a
	install -m 755 $(SHARED) $(DESTDIR)$(LIBDIR)/libgran.so.$(VERSION)
	ln -sf libgran.so.$(VERSION) $(DESTDIR)$(LIBDIR)/$(SONAME)
	ln -sf $(SONAME) $(DESTDIR)$(LIBDIR)/libgran.so
	sed -e 's|@PREFIX@|$(PREFIX)|' -e 's|@LIBDIR@|$(LIBDIR)|' -e 's|@INCLUDEDIR@|$(INCLUDEDIR)|' \
	    -e 's|@VERSION@|$(VERSION)|' -e 's|@OPENMP_LIBS@|$(OPENMP_LIBS)|' gran.pc.in > $(DESTDIR)$(LIBDIR)/pkgconfig/gran.pc
	install -m 644 $(F_MOD) $(DESTDIR)$(INCLUDEDIR)/gran.mod
	install -m 644 $(F_LIB) $(DESTDIR)$(LIBDIR)/libgran_fortran.a

# The Python package, copied where the system's python3 looks (no network needed).
PYTHON_SITE ?= $(PREFIX)/lib/python3/dist-packages
install-python:
	install -d $(DESTDIR)$(PYTHON_SITE)/gran
	install -m 644 bindings/python/gran/*.py $(DESTDIR)$(PYTHON_SITE)/gran/

clean:
	rm -rf build lib

-include $(OBJS:.o=.d)
