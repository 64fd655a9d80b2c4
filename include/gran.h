/**
 * @file gran.h
 * @brief libgran: granular dynamics (discrete element method) behind a stable C ABI.
 *
 * This header is the whole public contract of the library. It compiles as C99
 * (with -pedantic) and as C++.
 *
 * **Conventions.**
 * - Every fallible call returns a ::gran_status; ::GRAN_OK is 0. After a failure,
 *   gran_last_error() says what went wrong, which argument or particle, and what to do.
 * - A failed call changes nothing: bulk operations are all-or-nothing.
 * - Arrays passed in are copied. Arrays passed out are filled into caller buffers in
 *   ascending particle-id order. Vectors are stored as 3 consecutive doubles per particle
 *   (x0 y0 z0 x1 y1 z1 ...).
 * - No call aborts, prints, or lets an exception escape.
 *
 * **Ownership and threads.** A ::gran_system is created by gran_create() and owned by the
 * caller until gran_destroy(). The library keeps no global mutable state: distinct systems
 * may be used from different threads at the same time. One system must not be used from
 * two threads at once, not even for queries, since every call records its error message in
 * the system.
 *
 * **Units.** Any consistent set (reduced units with m = d = g = 1, or SI).
 */
#ifndef GRAN_H
#define GRAN_H

#include <stddef.h>
#include <stdint.h>

/** @brief Major version: changes only when the ABI breaks. */
#define GRAN_VERSION_MAJOR 0
/** @brief Minor version: new functionality, ABI compatible. */
#define GRAN_VERSION_MINOR 1
/** @brief Patch version: fixes only. */
#define GRAN_VERSION_PATCH 0
/** @brief The version as one number, MAJOR*10000 + MINOR*100 + PATCH. */
#define GRAN_VERSION_NUMBER \
    (GRAN_VERSION_MAJOR * 10000 + GRAN_VERSION_MINOR * 100 + GRAN_VERSION_PATCH)

/** @brief Marks a symbol as part of the exported ABI. */
#if defined(_WIN32)
#define GRAN_API
#elif defined(__GNUC__) || defined(__clang__)
#define GRAN_API __attribute__((visibility("default")))
#else
#define GRAN_API
#endif

#ifdef __cplusplus
extern "C" {
#endif

/** @brief Opaque handle to one simulated system: particles, contact law, box, integrator. */
typedef struct gran_system gran_system;

/** @brief Result of every fallible call. */
typedef enum gran_status {
    GRAN_OK = 0,         /**< Success. */
    GRAN_ERR_INVALID,    /**< An argument is invalid: NULL, non-finite, or out of its domain. */
    GRAN_ERR_NOMEM,      /**< Memory could not be allocated; the system is unchanged. */
    GRAN_ERR_STATE,      /**< The call is not allowed in the system's current state. */
    GRAN_ERR_RANGE,      /**< An id, index or buffer size is out of range. */
    GRAN_ERR_IO,         /**< A file could not be read or written. */
    GRAN_ERR_FORMAT,     /**< Input data is malformed. */
    GRAN_ERR_UNSTABLE,   /**< The integration became unstable (too large a step or NaN). */
    GRAN_ERR_INTERNAL    /**< A bug in libgran; please report it with the message. */
} gran_status;

/** @brief The contact laws (LAMMPS granular pair styles). */
typedef enum gran_model {
    /** Hookean, no shear history: LAMMPS `gran/hooke`, originally `gran/no_history`. */
    GRAN_HOOKE = 0,
    /** Hookean with shear history: `gran/hooke/history`, originally `gran/history`. */
    GRAN_HOOKE_HISTORY = 1,
    /** Hertzian with history, f = sqrt(delta*Ri*Rj/(Ri+Rj)): today's `gran/hertz/history`. */
    GRAN_HERTZ_HISTORY = 2,
    /** Hertzian with history, f = sqrt(delta/(Ri+Rj)): the original `gran/hertzian`. */
    GRAN_HERTZIAN = 3
} gran_model;

/* ------------------------------------------------------------------------------------ */
/** @name Lifecycle, errors and version */
/** @{ */

/**
 * @brief Create an empty system.
 *
 * Before stepping, set the box (gran_set_box()), the timestep (gran_set_timestep()) and
 * the contact law (gran_set_pair_style()). The skin defaults to 0.1, gravity to zero.
 * @param[out] out Receives the new handle; set to NULL on failure.
 * @return ::GRAN_OK on success.
 * @retval GRAN_ERR_INVALID @p out is NULL.
 * @retval GRAN_ERR_NOMEM   Allocation failed.
 */
GRAN_API gran_status gran_create(gran_system **out);

/**
 * @brief Destroy a system and free everything it owns.
 * @param[in] sys The system; NULL is a no-op.
 */
GRAN_API void gran_destroy(gran_system *sys);

/**
 * @brief The message of the last failed call on @p sys.
 * @param[in] sys The system, or NULL.
 * @return A NUL-terminated string owned by the system, valid until the next call on it;
 *         never NULL. Empty when the last call succeeded.
 */
GRAN_API const char *gran_last_error(const gran_system *sys);

/**
 * @brief A short, static description of a status code.
 * @param[in] status Any value.
 * @return A static string, never NULL ("unknown status" for values outside the enum).
 */
GRAN_API const char *gran_status_string(gran_status status);

/**
 * @brief The library's version as "MAJOR.MINOR.PATCH".
 * @return A static string.
 */
GRAN_API const char *gran_version_string(void);

/**
 * @brief The library's version as a number, for comparison with ::GRAN_VERSION_NUMBER.
 * @return MAJOR*10000 + MINOR*100 + PATCH of the library actually linked.
 */
GRAN_API int gran_version_number(void);

/** @} */
/* ------------------------------------------------------------------------------------ */
/** @name Configuration
 * Every successful setter (but gran_set_threads()) marks the system so that the next
 * gran_step() begins with a setup force evaluation that does not advance shear history,
 * as a LAMMPS `run` does. */
/** @{ */

/**
 * @brief Set the simulation box and its periodicity.
 *
 * On a periodic axis, positions are wrapped into [lo, hi) and image counts are kept.
 * On a non-periodic axis, [lo, hi] is the extent that particles must lie in when added or
 * placed; there is no wall, and particles that later move past it are still simulated.
 * The box must be set before particles are added, and cannot be changed once there are
 * particles.
 * @param[in,out] sys      The system.
 * @param[in]      lo       Lower corner, 3 values.
 * @param[in]      hi       Upper corner, 3 values, each greater than @p lo.
 * @param[in]      periodic 3 flags, 0 or 1.
 * @return ::GRAN_OK on success.
 * @retval GRAN_ERR_INVALID NULL pointer, non-finite value, hi <= lo, or a flag not 0/1.
 * @retval GRAN_ERR_STATE   Particles have already been added.
 */
GRAN_API gran_status gran_set_box(gran_system *sys, const double lo[3], const double hi[3],
                                  const int periodic[3]);

/**
 * @brief Set the fixed integration timestep.
 *
 * Pick at most 1/50 of the shortest contact time; for the Hooke models that is
 * pi / sqrt(kn/meff - gamma_n^2/4) (see @ref physics_timestep "Choosing a timestep").
 * @param[in,out] sys The system.
 * @param[in]      dt  Timestep, finite and > 0.
 * @return ::GRAN_OK on success.
 * @retval GRAN_ERR_INVALID NULL handle, or @p dt not finite and positive.
 */
GRAN_API gran_status gran_set_timestep(gran_system *sys, double dt);

/**
 * @brief Set gravity, a constant acceleration applied to every free particle.
 * @param[in,out] sys The system.
 * @param[in]      g   Acceleration vector, 3 finite values (default 0 0 0).
 * @return ::GRAN_OK on success.
 * @retval GRAN_ERR_INVALID NULL pointer or non-finite value.
 */
GRAN_API gran_status gran_set_gravity(gran_system *sys, const double g[3]);

/**
 * @brief Set the neighbor-list skin distance (default 0.1 length units).
 *
 * Pairs closer than Ri + Rj + skin are listed; the list is rebuilt when any particle has
 * moved more than skin/2 since the last build. A step that moves any particle more than
 * skin/2 fails with ::GRAN_ERR_UNSTABLE.
 * @param[in,out] sys  The system.
 * @param[in]      skin Finite and > 0.
 * @return ::GRAN_OK on success.
 * @retval GRAN_ERR_INVALID NULL handle, or @p skin not finite and positive.
 */
GRAN_API gran_status gran_set_skin(gran_system *sys, double skin);

/**
 * @brief Choose the contact law and its normal parameters (LAMMPS `pair_style gran/...`).
 *
 * Unless gran_set_tangential() has been called, kt = 2/7 kn and gamma_t = gamma_n / 2.
 * With @p dampflag 0, gamma_t = 0 regardless.
 * @param[in,out] sys      The system.
 * @param[in]      model    One of ::gran_model.
 * @param[in]      kn       Normal stiffness, > 0.
 * @param[in]      gamma_n  Normal damping (per unit effective mass), >= 0.
 * @param[in]      xmu      Coulomb friction coefficient, >= 0.
 * @param[in]      dampflag 1 for tangential damping, 0 for none.
 * @return ::GRAN_OK on success.
 * @retval GRAN_ERR_INVALID NULL handle, unknown model, non-finite or out-of-domain value.
 */
GRAN_API gran_status gran_set_pair_style(gran_system *sys, gran_model model, double kn,
                                         double gamma_n, double xmu, int dampflag);

/**
 * @brief Override the tangential stiffness and damping (LAMMPS Kt and gamma_t).
 *
 * The override persists across later gran_set_pair_style() calls. dampflag 0 still
 * forces gamma_t to 0.
 * @param[in,out] sys     The system.
 * @param[in]      kt      Tangential stiffness, >= 0.
 * @param[in]      gamma_t Tangential damping, >= 0.
 * @return ::GRAN_OK on success.
 * @retval GRAN_ERR_INVALID NULL handle, non-finite or negative value.
 */
GRAN_API gran_status gran_set_tangential(gran_system *sys, double kt, double gamma_t);

/**
 * @brief Clamp attractive normal contact forces to zero (LAMMPS `limit_damping`).
 * @param[in,out] sys The system.
 * @param[in]      on  1 to clamp, 0 for the default behaviour.
 * @return ::GRAN_OK on success.
 * @retval GRAN_ERR_INVALID NULL handle, or @p on not 0/1.
 */
GRAN_API gran_status gran_set_limit_damping(gran_system *sys, int on);

/**
 * @brief Look up a model by its LAMMPS style name.
 *
 * Accepts `hooke`, `hooke/history`, `hertz/history`, `no_history`, `history` and
 * `hertzian`, each with or without the `gran/` prefix.
 * @param[in]  name The style name.
 * @param[out] out  Receives the model.
 * @return ::GRAN_OK on success.
 * @retval GRAN_ERR_INVALID NULL pointer or unknown name; @p out is left unchanged.
 */
GRAN_API gran_status gran_model_from_name(const char *name, gran_model *out);

/**
 * @brief The LAMMPS style name of a model.
 * @param[in] model Any value.
 * @return A static string: today's name, such as "gran/hooke/history"; "gran/hertzian"
 *         for ::GRAN_HERTZIAN, which today's LAMMPS no longer has; "unknown" for values
 *         outside the enum.
 */
GRAN_API const char *gran_model_name(gran_model model);

/**
 * @brief Set the number of threads used inside this system.
 *
 * This build is single-threaded: only 1 is accepted. Results never depend on it.
 * @param[in,out] sys      The system.
 * @param[in]      nthreads Number of threads, >= 1.
 * @return ::GRAN_OK on success.
 * @retval GRAN_ERR_INVALID NULL handle or @p nthreads < 1.
 * @retval GRAN_ERR_RANGE   More threads than this build supports.
 */
GRAN_API gran_status gran_set_threads(gran_system *sys, int nthreads);

/** @} */
/* ------------------------------------------------------------------------------------ */
/** @name Particles */
/** @{ */

/**
 * @brief Add spheres. All-or-nothing.
 *
 * Mass is density * 4/3 pi r^3; the moment of inertia is 2/5 m r^2. On periodic axes,
 * positions outside the box are wrapped and their image counts set accordingly.
 * @param[in,out] sys     The system; its box must be set.
 * @param[in]      n       Number of particles (0 is allowed and does nothing).
 * @param[in]      x       Positions, 3n values.
 * @param[in]      v       Velocities, 3n values, or NULL for zero.
 * @param[in]      omega   Angular velocities, 3n values, or NULL for zero.
 * @param[in]      radius  Radii, n values, > 0.
 * @param[in]      density Densities, n values, > 0.
 * @param[out]     ids     Receives the n new ids, or NULL. Ids are 0, 1, 2, ... in insertion
 *                         order and never reused.
 * @return ::GRAN_OK on success.
 * @retval GRAN_ERR_INVALID NULL handle or required array, non-finite value, radius or
 *                          density <= 0, or a particle outside the box on a non-periodic axis.
 * @retval GRAN_ERR_STATE   The box has not been set.
 * @retval GRAN_ERR_RANGE   The system would exceed 2^27 particles.
 * @retval GRAN_ERR_NOMEM   Allocation failed.
 */
GRAN_API gran_status gran_add_particles(gran_system *sys, size_t n, const double *x,
                                        const double *v, const double *omega,
                                        const double *radius, const double *density,
                                        int64_t *ids);

/**
 * @brief Freeze or release one particle (LAMMPS `fix freeze`).
 *
 * A frozen particle never moves: freezing sets its velocity and angular velocity to zero,
 * and it reports zero force and torque. Pairs of frozen particles are skipped (as with
 * LAMMPS `neigh_modify exclude`), so two touching particles that are both frozen lose
 * their contact history. A free particle touching a frozen one uses its own mass as the
 * effective mass.
 * @param[in,out] sys    The system.
 * @param[in]      id     Particle id.
 * @param[in]      frozen 1 to freeze, 0 to release.
 * @return ::GRAN_OK on success.
 * @retval GRAN_ERR_INVALID NULL handle or @p frozen not 0/1.
 * @retval GRAN_ERR_RANGE   Unknown id.
 */
GRAN_API gran_status gran_set_frozen(gran_system *sys, int64_t id, int frozen);

/**
 * @brief Whether a particle is frozen.
 * @param[in]  sys    The system.
 * @param[in]  id     Particle id.
 * @param[out] frozen Receives 1 or 0.
 * @return ::GRAN_OK on success.
 * @retval GRAN_ERR_INVALID NULL pointer.
 * @retval GRAN_ERR_RANGE   Unknown id.
 */
GRAN_API gran_status gran_get_frozen(const gran_system *sys, int64_t id, int *frozen);

/**
 * @brief Number of particles.
 * @param[in] sys The system; NULL gives 0.
 * @return The particle count.
 */
GRAN_API size_t gran_count(const gran_system *sys);

/**
 * @brief Replace all positions. All-or-nothing.
 *
 * Positions may be unwrapped on periodic axes: they are wrapped and the image counts are
 * set from them. On non-periodic axes they must lie inside the box given to gran_set_box().
 * @param[in,out] sys The system.
 * @param[in]      x   3n positions in ascending id order.
 * @param[in]      n   Must equal gran_count().
 * @return ::GRAN_OK on success.
 * @retval GRAN_ERR_INVALID NULL pointer, non-finite value, or a position outside the box.
 * @retval GRAN_ERR_RANGE   @p n differs from gran_count().
 */
GRAN_API gran_status gran_set_positions(gran_system *sys, const double *x, size_t n);

/**
 * @brief Replace all velocities. All-or-nothing. Frozen particles must get zero.
 * @param[in,out] sys The system.
 * @param[in]      v   3n velocities in ascending id order.
 * @param[in]      n   Must equal gran_count().
 * @return ::GRAN_OK on success.
 * @retval GRAN_ERR_INVALID NULL pointer, non-finite value, or nonzero for a frozen particle.
 * @retval GRAN_ERR_RANGE   @p n differs from gran_count().
 */
GRAN_API gran_status gran_set_velocities(gran_system *sys, const double *v, size_t n);

/**
 * @brief Replace all angular velocities. All-or-nothing. Frozen particles must get zero.
 * @param[in,out] sys   The system.
 * @param[in]      omega 3n angular velocities in ascending id order.
 * @param[in]      n     Must equal gran_count().
 * @return ::GRAN_OK on success.
 * @retval GRAN_ERR_INVALID NULL pointer, non-finite value, or nonzero for a frozen particle.
 * @retval GRAN_ERR_RANGE   @p n differs from gran_count().
 */
GRAN_API gran_status gran_set_omegas(gran_system *sys, const double *omega, size_t n);

/** @} */
/* ------------------------------------------------------------------------------------ */
/** @name Running */
/** @{ */

/**
 * @brief Advance the system by @p nsteps velocity-Verlet steps.
 *
 * The first step after any change of state begins with a setup force evaluation that
 * does not advance shear history. Calling gran_step(sys, 1) n times gives bitwise the
 * same state as gran_step(sys, n). Steps completed before a failure are kept.
 *
 * Before each step, the step is checked: if a particle would move more than skin/2 or
 * reach a non-finite velocity, the call fails with ::GRAN_ERR_UNSTABLE and the system is
 * left exactly at the end of the last complete step (the message names the particle and
 * the step). Only the neighbor list may have been rebuilt (see gran_neighbor_count()):
 * particles, forces and contact history are as they were. A non-finite velocity produced
 * by the last half kick of the call is reported after that step, which is then kept.
 * If memory runs out while the neighbor list is rebuilt in the middle of a step, the
 * call fails with ::GRAN_ERR_NOMEM after that step's drift; the system stays consistent
 * and the next call restarts from a setup evaluation.
 * @param[in,out] sys    The system; box, timestep and pair style must be set.
 * @param[in]      nsteps Number of steps, >= 0.
 * @return ::GRAN_OK on success.
 * @retval GRAN_ERR_INVALID  NULL handle or negative @p nsteps.
 * @retval GRAN_ERR_STATE    Box, timestep or pair style not set, or a periodic box too
 *                           small for the particles and skin.
 * @retval GRAN_ERR_UNSTABLE A particle would move more than skin/2 in one step, or a
 *                           value became non-finite.
 * @retval GRAN_ERR_NOMEM    Allocation failed.
 */
GRAN_API gran_status gran_step(gran_system *sys, int64_t nsteps);

/**
 * @brief Number of steps completed since creation.
 * @param[in] sys The system; NULL gives 0.
 * @return The step count.
 */
GRAN_API int64_t gran_current_step(const gran_system *sys);

/**
 * @brief Simulated time since creation (sum of the timesteps taken).
 * @param[in] sys The system; NULL gives 0.
 * @return The time.
 */
GRAN_API double gran_current_time(const gran_system *sys);

/** @} */
/* ------------------------------------------------------------------------------------ */
/** @name Reading state
 * Each getter fills a caller buffer in ascending id order. @p n is the buffer's capacity
 * in particles (3 values each for vectors) and must be at least gran_count(). */
/** @{ */

/**
 * @brief Particle ids.
 * @param[in]  sys The system.
 * @param[out] ids Buffer of @p n values.
 * @param[in]  n   Capacity in particles.
 * @return ::GRAN_OK on success.
 * @retval GRAN_ERR_INVALID NULL pointer.
 * @retval GRAN_ERR_RANGE   @p n < gran_count().
 */
GRAN_API gran_status gran_get_ids(const gran_system *sys, int64_t *ids, size_t n);

/**
 * @brief Positions, wrapped into the box on periodic axes.
 * @param[in]  sys The system.
 * @param[out] x   Buffer of 3n values.
 * @param[in]  n   Capacity in particles.
 * @return ::GRAN_OK on success.
 * @retval GRAN_ERR_INVALID NULL pointer.
 * @retval GRAN_ERR_RANGE   @p n < gran_count().
 */
GRAN_API gran_status gran_get_positions(const gran_system *sys, double *x, size_t n);

/**
 * @brief Periodic image counts; the unwrapped position is x + image * (hi - lo).
 * @param[in]  sys   The system.
 * @param[out] image Buffer of 3n values.
 * @param[in]  n     Capacity in particles.
 * @return ::GRAN_OK on success.
 * @retval GRAN_ERR_INVALID NULL pointer.
 * @retval GRAN_ERR_RANGE   @p n < gran_count().
 */
GRAN_API gran_status gran_get_images(const gran_system *sys, int32_t *image, size_t n);

/**
 * @brief Velocities.
 * @param[in]  sys The system.
 * @param[out] v   Buffer of 3n values.
 * @param[in]  n   Capacity in particles.
 * @return ::GRAN_OK on success.
 * @retval GRAN_ERR_INVALID NULL pointer.
 * @retval GRAN_ERR_RANGE   @p n < gran_count().
 */
GRAN_API gran_status gran_get_velocities(const gran_system *sys, double *v, size_t n);

/**
 * @brief Angular velocities.
 * @param[in]  sys   The system.
 * @param[out] omega Buffer of 3n values.
 * @param[in]  n     Capacity in particles.
 * @return ::GRAN_OK on success.
 * @retval GRAN_ERR_INVALID NULL pointer.
 * @retval GRAN_ERR_RANGE   @p n < gran_count().
 */
GRAN_API gran_status gran_get_omegas(const gran_system *sys, double *omega, size_t n);

/**
 * @brief Total forces of the last force evaluation: contacts plus gravity; zero for frozen
 *        particles and before the first step.
 * @param[in]  sys The system.
 * @param[out] f   Buffer of 3n values.
 * @param[in]  n   Capacity in particles.
 * @return ::GRAN_OK on success.
 * @retval GRAN_ERR_INVALID NULL pointer.
 * @retval GRAN_ERR_RANGE   @p n < gran_count().
 */
GRAN_API gran_status gran_get_forces(const gran_system *sys, double *f, size_t n);

/**
 * @brief Total torques of the last force evaluation; zero for frozen particles.
 * @param[in]  sys The system.
 * @param[out] t   Buffer of 3n values.
 * @param[in]  n   Capacity in particles.
 * @return ::GRAN_OK on success.
 * @retval GRAN_ERR_INVALID NULL pointer.
 * @retval GRAN_ERR_RANGE   @p n < gran_count().
 */
GRAN_API gran_status gran_get_torques(const gran_system *sys, double *t, size_t n);

/**
 * @brief Radii.
 * @param[in]  sys The system.
 * @param[out] r   Buffer of @p n values.
 * @param[in]  n   Capacity in particles.
 * @return ::GRAN_OK on success.
 * @retval GRAN_ERR_INVALID NULL pointer.
 * @retval GRAN_ERR_RANGE   @p n < gran_count().
 */
GRAN_API gran_status gran_get_radii(const gran_system *sys, double *r, size_t n);

/**
 * @brief Masses (density * 4/3 pi r^3).
 * @param[in]  sys The system.
 * @param[out] m   Buffer of @p n values.
 * @param[in]  n   Capacity in particles.
 * @return ::GRAN_OK on success.
 * @retval GRAN_ERR_INVALID NULL pointer.
 * @retval GRAN_ERR_RANGE   @p n < gran_count().
 */
GRAN_API gran_status gran_get_masses(const gran_system *sys, double *m, size_t n);

/**
 * @brief Kinetic energy of all particles.
 * @param[in]  sys              The system.
 * @param[out] ke_translational Receives sum of 1/2 m v^2.
 * @param[out] ke_rotational    Receives sum of 1/2 I omega^2, with I = 2/5 m r^2.
 * @return ::GRAN_OK on success.
 * @retval GRAN_ERR_INVALID NULL pointer.
 */
GRAN_API gran_status gran_get_energy(const gran_system *sys, double *ke_translational,
                                     double *ke_rotational);

/**
 * @brief Number of particle pairs in contact at the last force evaluation.
 * @param[in] sys The system; NULL gives 0.
 * @return The contact count.
 */
GRAN_API size_t gran_contact_count(const gran_system *sys);

/**
 * @brief Number of particle pairs in the neighbor list (closer than Ri + Rj + skin at the
 *        last rebuild, frozen pairs excluded): the half-list size LAMMPS reports as
 *        "Total # of neighbors". Useful for tuning the skin.
 * @param[in] sys The system; NULL gives 0.
 * @return The number of listed pairs.
 */
GRAN_API size_t gran_neighbor_count(const gran_system *sys);

/** @} */

#ifdef __cplusplus
}
#endif

#endif /* GRAN_H */
