"""Draw the documentation figures from the data that `make figures` measured.

    /usr/bin/python3 docs/figures/plot.py DATA_DIR IMAGE_DIR

DATA_DIR holds the output of docs/figures/collisions.c, docs/figures/pour_energy.c and
examples/c/pour.c (see docs/figures/Makefile.inc); the PNGs go to IMAGE_DIR. Every point
drawn is measured; every line is the closed form it is compared with. Reduced units:
diameter d = 1, density rho = 1, gravity g = 1.
"""
import math
import os
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402  (after choosing the backend)
import numpy as np  # noqa: E402
from matplotlib.collections import PatchCollection  # noqa: E402
from matplotlib.colors import LogNorm  # noqa: E402
from matplotlib.patches import Circle  # noqa: E402

DPI = 110


def save(fig, out_dir, name):
    # no software version or date in the file: the same data gives the same bytes
    fig.savefig(os.path.join(out_dir, name), dpi=DPI, metadata={"Software": None})
    plt.close(fig)
    print("wrote", os.path.join(out_dir, name))


def parameters(path):
    """The `#@ name value ...` line a data file of collisions.c starts with."""
    with open(path) as f:
        for line in f:
            if line.startswith("#@"):
                fields = line.split()[1:]
                return {k: float(v) for k, v in zip(fields[::2], fields[1::2])}
    sys.exit("%s: no #@ parameter line" % path)


def restitution(data_dir, out_dir):
    path = os.path.join(data_dir, "restitution.dat")
    gamma, e_an, e50, e500, _tc, _tc50, _tc500 = np.loadtxt(path, unpack=True)
    p = parameters(path)
    kn, meff = p["kn"], p["meff"]
    g = np.linspace(0.0, gamma.max() * 1.08, 400)
    tc = math.pi / np.sqrt(kn / meff - g * g / 4.0)
    fig, (top, bottom) = plt.subplots(2, 1, figsize=(6.4, 5.6), sharex=True,
                                      gridspec_kw={"height_ratios": [3, 1.3]})
    top.plot(g, np.exp(-g * tc / 2.0), "k-", lw=1.2,
             label=r"analytic $e=\exp(-\gamma_n t_c/2)$")
    top.plot(gamma, e50, "o", color="C0", label=r"libgran, $\Delta t = t_c/50$")
    top.plot(gamma, e500, "s", mfc="none", color="C3", label=r"libgran, $\Delta t = t_c/500$")
    top.set_ylabel("coefficient of restitution $e$")
    top.set_ylim(0.0, 1.05)
    top.set_title(r"gran/hooke/history, $k_n = %g$, two spheres $d=1$, $\rho=1$" % kn)
    top.legend(frameon=False)
    bottom.axhline(0.0, color="k", lw=0.8)
    bottom.plot(gamma, e50 - e_an, "o-", color="C0", ms=4, lw=0.8)
    bottom.plot(gamma, e500 - e_an, "s-", mfc="none", color="C3", ms=4, lw=0.8)
    bottom.set_ylabel("measured $-$\nanalytic")
    bottom.set_xlabel(r"normal damping $\gamma_n$  [$\sqrt{g/d}$]")
    fig.tight_layout()
    save(fig, out_dir, "restitution.png")
    print("  restitution: worst |measured - analytic| %.4f at dt = tc/50, %.4f at tc/500"
          % (np.max(np.abs(e50 - e_an)), np.max(np.abs(e500 - e_an))))


def hertz(data_dir, out_dir):
    path = os.path.join(data_dir, "hertz.dat")
    v, tc, tc_an, _e, _dt = np.loadtxt(path, unpack=True)
    p = parameters(path)
    meff, k, prefactor = p["meff"], p["k"], p["prefactor"]
    vv = np.logspace(math.log10(v.min()) - 0.2, math.log10(v.max()) + 0.2, 200)
    fig, (top, bottom) = plt.subplots(2, 1, figsize=(6.4, 5.6), sharex=True,
                                      gridspec_kw={"height_ratios": [3, 1.3]})
    top.loglog(vv, prefactor * (meff ** 2 / (k ** 2 * vv)) ** 0.2, "k-", lw=1.2,
               label=r"analytic $t_c = %.4f\,(m_\mathrm{eff}^2/(k^2 v))^{1/5}$" % prefactor)
    top.loglog(v, tc, "o", color="C0", label=r"libgran, $\Delta t = t_c/50$")
    slope = np.polyfit(np.log(v), np.log(tc), 1)[0]
    top.set_ylabel(r"contact time $t_c$  [$\sqrt{d/g}$]")
    top.set_title(r"gran/hertz/history, $\gamma_n = 0$, $k = k_n\sqrt{R_\mathrm{eff}} = %g$"
                  % k)
    top.text(0.97, 0.9, "fitted slope %.5f (law: $-1/5$)" % slope, transform=top.transAxes,
             ha="right")
    top.legend(frameon=False, loc="lower left")
    bottom.axhline(0.0, color="k", lw=0.8)
    bottom.semilogx(v, 100.0 * (tc / tc_an - 1.0), "o-", color="C0", ms=4, lw=0.8)
    bottom.set_ylabel("measured/analytic\n$-$ 1  [%]")
    bottom.set_xlabel(r"impact speed $v$  [$\sqrt{g d}$]")
    fig.tight_layout()
    save(fig, out_dir, "hertz_contact_time.png")
    print("  hertz: worst relative difference %.2e, fitted slope %.6f"
          % (np.max(np.abs(tc / tc_an - 1.0)), slope))


def pour_table(path):
    """The 20 rows that examples/c/pour.c printed: step, time, kinetic energy, ..."""
    rows = []
    with open(path) as f:
        for line in f:
            fields = line.split()
            if len(fields) == 5 and fields[0].isdigit():
                rows.append([float(x) for x in fields])
    return np.array(rows)


def pour_energy(data_dir, out_dir):
    _step, t, ke_t, ke_r, _contacts = np.loadtxt(os.path.join(data_dir, "pour_energy.dat"),
                                                  unpack=True)
    table = pour_table(os.path.join(data_dir, "pour.log"))
    fig, ax = plt.subplots(figsize=(6.4, 4.4))
    ax.semilogy(t, ke_t + ke_r, "k-", lw=1.2, label="total, every 20 steps")
    ax.semilogy(t, ke_t, "-", color="C0", lw=0.9, label="translational")
    spinning = ke_r > 0  # zero until the first contact
    ax.semilogy(t[spinning], ke_r[spinning], "-", color="C3", lw=0.9, label="rotational")
    ax.semilogy(table[:, 1], table[:, 2], "o", mfc="none", color="k", ms=7,
                label="total, as make demo prints it")
    ax.set_ylim(1e-3, None)
    ax.set_xlabel(r"time  [$\sqrt{d/g}$]")
    ax.set_ylabel(r"kinetic energy  [$\rho\, g\, d^4$]")
    ax.set_title("the demo: 2880 grains poured onto a frozen rough bed")
    ax.legend(frameon=False, loc="lower left")
    fig.tight_layout()
    save(fig, out_dir, "pour_energy.png")
    # the figure program's samples at the demo's rows, against the demo's 6 digits
    at = {round(x, 3): y for x, y in zip(t, ke_t + ke_r)}
    worst = max(abs(at[round(r[1], 3)] / r[2] - 1.0) for r in table)
    print("  pour energy: %d samples; the demo's %d printed values match to %.1e"
          % (len(t), len(table), worst))


def side_view(ax, state, radius, free, norm, ztop, title):
    """Spheres as circles of their radius, projected on the x-z plane, seen along +y."""
    x, y, z = state[:, 0], state[:, 1], state[:, 2]
    speed = np.linalg.norm(state[:, 3:6], axis=1)
    order = np.argsort(-y)  # the far side first, so that the near side covers it
    bed = [Circle((x[i], z[i]), radius[i]) for i in order if not free[i]]
    grains = [i for i in order if free[i]]
    ax.add_collection(PatchCollection(bed, facecolor="0.75", edgecolor="0.45", lw=0.3))
    coll = PatchCollection([Circle((x[i], z[i]), radius[i]) for i in grains], cmap="viridis",
                           norm=norm, edgecolor="k", lw=0.2)
    coll.set_array(np.clip(speed[grains], norm.vmin, None))
    ax.add_collection(coll)
    ax.set_xlim(0.0, 30.0)
    ax.set_ylim(-1.0, ztop)
    ax.set_aspect("equal")
    ax.set_ylabel(r"$z$  [$d$]")
    ax.set_title(title, fontsize="medium")
    return coll


def pour_snapshot(data_dir, out_dir):
    radius, frozen = np.loadtxt(os.path.join(data_dir, "pour_particles.dat"), unpack=True)
    free = frozen == 0
    early = np.loadtxt(os.path.join(data_dir, "pour_early.state"))
    final = np.loadtxt(os.path.join(data_dir, "pour.state"))
    speeds = [np.linalg.norm(s[free, 3:6], axis=1) for s in (early, final)]
    # one colour scale for both; slower than 1e-4 is drawn as 1e-4
    norm = LogNorm(vmin=1e-4, vmax=max(s.max() for s in speeds))
    ztop = max(np.max(s[:, 2] + radius) for s in (early, final)) + 0.3
    fig, axes = plt.subplots(2, 1, figsize=(9.0, 4.6), sharex=True, constrained_layout=True)
    side_view(axes[0], early, radius, free, norm, ztop,
              "t = 2, landing (from the sampled copy)")
    coll = side_view(axes[1], final, radius, free, norm, ztop,
                     "t = 16, settled (the state file of examples/c/pour.c)")
    axes[1].set_xlabel(r"$x$  [$d$]")
    fig.colorbar(coll, ax=axes, label=r"speed  [$\sqrt{g d}$]", extend="min", pad=0.01)
    fig.suptitle("the demo seen along y: 2880 grains, frozen bed grey")
    save(fig, out_dir, "pour_snapshot.png")
    for name, s in zip(("t = 2", "t = 16"), speeds):
        print("  snapshot %s: grain speeds %.2e to %.2e, median %.2e"
              % (name, s.min(), s.max(), np.median(s)))


def main():
    if len(sys.argv) != 3:
        sys.exit("usage: plot.py DATA_DIR IMAGE_DIR")
    data_dir, out_dir = sys.argv[1], sys.argv[2]
    os.makedirs(out_dir, exist_ok=True)
    restitution(data_dir, out_dir)
    hertz(data_dir, out_dir)
    pour_energy(data_dir, out_dir)
    pour_snapshot(data_dir, out_dir)


if __name__ == "__main__":
    main()
