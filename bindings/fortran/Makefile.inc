# bindings/fortran/Makefile.inc: the Fortran binding (module gran). Include it from the
# top-level Makefile after SHARED, STATIC and RPATH are defined:
#     include bindings/fortran/Makefile.inc
# or, before integration:  make -f Makefile -f bindings/fortran/Makefile.inc fortran-check
#
#   make fortran            build/fortran/gran.mod, build/fortran/gran.o, lib/libgran_fortran.a
#   make fortran-check      build and run tests/fortran/test_gran and test_legacy
#   make fortran-memcheck   test_gran under Valgrind (any error or leak fails)
#   make fortran-demo       build and run examples/fortran/pour.f90 (build/examples/pour_fortran)
#
# Users compile with -I<dir of gran.mod> and link  libgran_fortran.a -lgran.

# GNU make predefines FC = f77, so `FC ?= gfortran` would never take effect.
ifeq ($(origin FC),default)
FC := gfortran
endif
FFLAGS ?= $(OPT) -g
F_DIR := build/fortran
F_STRICT := -std=f2008 -Wall -Wextra -pedantic
# the tests compare reals exactly on purpose and call impure query functions in expressions
F_TEST_FLAGS := $(F_STRICT) -Wno-compare-reals -Wno-function-elimination
F_MOD := $(F_DIR)/gran.mod
F_OBJ := $(F_DIR)/gran.o
F_LIB := lib/libgran_fortran.a
F_RPATH := -Wl,-rpath,$(CURDIR)/lib
F_LINK := $(F_LIB) -Llib -lgran $(F_RPATH)
F_TESTS := build/tests/fortran/test_gran build/tests/fortran/test_legacy

.PHONY: fortran fortran-check fortran-memcheck fortran-demo deps-fortran

deps-fortran:
	@sh tools/ensure-packages.sh gfortran

fortran: $(F_LIB) $(F_MOD)

$(F_OBJ): bindings/fortran/gran.f90 | deps-fortran
	@mkdir -p $(F_DIR)
	$(FC) $(FFLAGS) $(F_STRICT) -fPIC -J $(F_DIR) -c $< -o $@

# gran.mod is written by the same compilation as gran.o (recompiled if only it is missing)
$(F_MOD): $(F_OBJ)
	@test -f $@ || $(FC) $(FFLAGS) $(F_STRICT) -fPIC -J $(F_DIR) -c bindings/fortran/gran.f90 -o $(F_OBJ)

$(F_LIB): $(F_OBJ)
	@mkdir -p lib
	rm -f $@
	ar rcs $@ $^

build/tests/fortran/test_gran: tests/fortran/test_gran.f90 $(F_MOD) $(F_LIB) $(SHARED)
	@mkdir -p $(dir $@)
	$(FC) $(FFLAGS) $(F_TEST_FLAGS) -I$(F_DIR) $< -o $@ $(F_LINK)

build/tests/fortran/test_legacy: tests/fortran/test_legacy.f $(F_MOD) $(F_LIB) $(SHARED)
	@mkdir -p $(dir $@)
	$(FC) $(FFLAGS) -ffixed-form -std=f2008 -Wall -pedantic -I$(F_DIR) $< -o $@ $(F_LINK)

build/examples/pour_fortran: examples/fortran/pour.f90 $(F_MOD) $(F_LIB) $(SHARED)
	@mkdir -p $(dir $@)
	$(FC) $(FFLAGS) $(F_STRICT) -ffp-contract=off -I$(F_DIR) -J $(dir $@) $< -o $@ $(F_LINK)

fortran-check: $(F_TESTS) build/examples/pour_fortran
	@status=0; for t in $(F_TESTS); do echo "== $$t"; \
	  (cd build/tests/fortran && ./$$(basename $$t)) || status=1; done; exit $$status

fortran-memcheck: $(F_TESTS)
	@status=0; for t in $(F_TESTS); do echo "== valgrind $$t"; \
	  (cd build/tests/fortran && valgrind --error-exitcode=99 --leak-check=full \
	    --show-leak-kinds=definite,indirect,possible \
	    --errors-for-leak-kinds=definite,indirect,possible -q ./$$(basename $$t)) || status=1; \
	done; exit $$status

fortran-demo: build/examples/pour_fortran
	./build/examples/pour_fortran
