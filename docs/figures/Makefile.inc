# Figures for the documentation, from real runs, and the check of docs/migration.md
# (included by the Makefile).
#   make figures          measure, then draw docs/img/*.png with matplotlib (about 25 s)
#   make deps-figures     Debian's python3-matplotlib
#   make chute            build and run examples/c/chute.c (a few seconds)
#   make migration-check  run the chute of docs/migration.md in libgran and in LAMMPS and
#                         compare; the page's code and table must be what was run
# docs/figures/*.c are small programs against lib/libgran.so that print data columns;
# docs/figures/plot.py draws them.

FIG_DATA := build/figures
FIG_PYTHON ?= /usr/bin/python3

.PHONY: figures deps-figures chute migration-check

deps-figures:
	@sh tools/ensure-packages.sh python3-matplotlib

$(FIG_DATA)/collisions $(FIG_DATA)/pour_energy: $(FIG_DATA)/%: docs/figures/%.c include/gran.h $(SHARED)
	@mkdir -p $(dir $@)
	$(CC) $(CFLAGS) -std=c99 -pedantic -Wall -Wextra -Werror -Iinclude $< -o $@ -Llib -lgran $(RPATH) -lm

$(FIG_DATA)/restitution.dat $(FIG_DATA)/hertz.dat: $(FIG_DATA)/%.dat: $(FIG_DATA)/collisions
	./$< $* > $@.tmp && mv $@.tmp $@

# The demo itself, and a copy of its run that samples the energy every 20 steps; cmp
# proves that the copy ran the demo's system bit for bit.
$(FIG_DATA)/pour.state: build/examples/pour
	@mkdir -p $(dir $@)
	./build/examples/pour $@.tmp > $(FIG_DATA)/pour.log && mv $@.tmp $@

$(FIG_DATA)/pour_energy.dat: $(FIG_DATA)/pour_energy $(FIG_DATA)/pour.state
	./$< $@.tmp $(FIG_DATA)/pour_particles.dat $(FIG_DATA)/pour_replica.state \
	    $(FIG_DATA)/pour_early.state
	cmp $(FIG_DATA)/pour.state $(FIG_DATA)/pour_replica.state
	mv $@.tmp $@

figures: $(FIG_DATA)/restitution.dat $(FIG_DATA)/hertz.dat $(FIG_DATA)/pour_energy.dat | deps-figures
	$(FIG_PYTHON) docs/figures/plot.py $(FIG_DATA) docs/img

# The chute flow of docs/migration.md, a translation of LAMMPS's bench/in.chute.
build/examples/chute: examples/c/chute.c include/gran.h $(SHARED)
	@mkdir -p $(dir $@)
	$(CC) $(CFLAGS) -std=c99 -pedantic -Wall -Wextra -Werror -Iinclude $< -o $@ -Llib -lgran $(RPATH) -lm

chute: build/examples/chute
	cd build/examples && ./chute

migration-check: build/examples/chute | deps-test
	$(FIG_PYTHON) docs/figures/migration_check.py build/examples/chute build/migration
