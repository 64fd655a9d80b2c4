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
 * - From inside the post-force callback (gran_set_post_force_callback()), the getters and
 *   gran_add_forces() may be called; every call that changes the system returns
 *   ::GRAN_ERR_STATE and changes nothing.
 *
 * **Ownership and threads.** A ::gran_system is created by gran_create() and owned by the
 * caller until gran_destroy(). The library keeps no global mutable state: distinct systems
 * may be used from different threads at the same time. One system must not be used from
 * two threads at once, not even for queries, since every call records its error message in
 * the system. Within a system, gran_set_threads() lets gran_step() use OpenMP threads;
 * results are bit for bit the same for any thread count.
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
#define GRAN_VERSION_MINOR 3
/** @brief Patch version: fixes only. */
#define GRAN_VERSION_PATCH 13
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
    GRAN_ERR_INTERNAL,   /**< A bug in libgran; please report it with the message. */
    GRAN_ERR_CALLBACK    /**< A callback (post-force or progress) asked gran_step() to stop. */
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
 * Pairs closer than Ri + Rj + skin are listed. The list is rebuilt once it could miss a
 * contact: when some particle has moved more than skin/2 since the last build and the
 * displacements since then no longer fit in a box whose diagonal is one skin (a flow
 * that carries every particle along is not rebuilt for that). A step that moves any
 * particle more than skin/2 fails with ::GRAN_ERR_UNSTABLE.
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
 * @brief Set the number of threads that step this system (default 1).
 *
 * The force evaluation, the integration and the neighbor search run on up to
 * @p nthreads OpenMP threads, started by the calling thread for this system alone.
 * Results are bit for bit the same for any thread count: each particle's force is
 * summed in an order fixed by the particles alone, each contact's history is written
 * by one thread, and no floating-point sum depends on scheduling. A thread that finishes
 * its share of a loop (the pair loop, an integration pass, the neighbor search) takes
 * work left by the others, so that cores of unequal speed (a busy neighbour on a shared
 * host, a hybrid CPU's small cores) finish together; which thread does what then varies,
 * the results do not. The count is not part of a checkpoint: a loaded system starts
 * with 1. A build without OpenMP accepts only 1.
 * Contact tracking (gran_track_contacts()) runs the pair loop on one thread, in the same
 * order; the setup evaluation that begins a gran_step() call after a change of state
 * runs on all of them (since 0.3.12).
 * @param[in,out] sys      The system.
 * @param[in]      nthreads Number of threads, 1 to 256.
 * @return ::GRAN_OK on success.
 * @retval GRAN_ERR_INVALID NULL handle or @p nthreads < 1.
 * @retval GRAN_ERR_RANGE   More threads than this build supports (256, or 1 without
 *                          OpenMP).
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
 * @param[out]     ids     Receives the n new ids, or NULL. Ids count up from 0 in insertion
 *                         order and are never reused, even after removal.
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
 * If memory runs out in the middle of a step (while the neighbor list is rebuilt or
 * forces are evaluated), the call fails with ::GRAN_ERR_NOMEM after that step's drift and
 * the next call restarts from a setup evaluation. Until then gran_get_forces() reports
 * what the step had summed, or zeros (a rebuild in a step of a large system first hands
 * the pages of the spent forces back, for its own use). Contacts that the failed evaluation
 * had reached keep that step's history update. With contact tracking, contacts, stress
 * and the energy budget are refused (::GRAN_ERR_STATE) until the next call has
 * evaluated forces; the budget books what the cut-short step left unbalanced as
 * injected energy, and still balances.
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
 * @brief Total forces of the last force evaluation: contacts (with particles and walls),
 *        gravity, external forces and those added by the callback; zero for frozen
 *        particles and before the first step. After gran_step() ran out of memory in a
 *        step, the step's partial sums or zeros, until the next call evaluates.
 * @param[in]  sys The system.
 * @param[out] f   Buffer of 3n values.
 * @param[in]  n   Capacity in particles.
 * @return ::GRAN_OK on success.
 * @retval GRAN_ERR_INVALID NULL pointer.
 * @retval GRAN_ERR_RANGE   @p n < gran_count().
 */
GRAN_API gran_status gran_get_forces(const gran_system *sys, double *f, size_t n);

/**
 * @brief Total torques of the last force evaluation; zero for frozen particles (after
 *        gran_step() ran out of memory in a step, as gran_get_forces()).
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
 *        "Total # of neighbors". Useful for tuning the skin. From gran_remove_particles()
 *        to the next step, which rebuilds the list, it counts only the pairs that hold
 *        contact history.
 * @param[in] sys The system; NULL gives 0.
 * @return The number of listed pairs.
 */
GRAN_API size_t gran_neighbor_count(const gran_system *sys);

/**
 * @brief Where the time of gran_step() calls went, as LAMMPS's timing breakdown
 *        (Pair, Neigh, Modify) reports it: wall-clock seconds since the system was
 *        created or gran_reset_profile() was called. Not part of a checkpoint.
 */
typedef struct gran_profile {
    int64_t steps;            /**< Steps taken. */
    int64_t neighbor_builds;  /**< Neighbor-list builds, those of setups included. */
    double pair_seconds;      /**< The pair loop: contact forces and history. */
    double neighbor_seconds;  /**< Neighbor-list builds, with the storage reorderings. */
    double integrate_seconds; /**< Kicks, drifts and the stability checks (and gravity and
                                   held external forces, which the second kick adds when
                                   no wall, callback or tracking comes between). */
    double other_seconds;     /**< The rest of gran_step(): walls, callbacks, contact
                                   tracking, the setup evaluation, ... */
} gran_profile;

/**
 * @brief The time spent in gran_step() calls, by part (see #gran_profile).
 * @param[in]  sys The system.
 * @param[out] out Receives the profile.
 * @return ::GRAN_OK on success.
 * @retval GRAN_ERR_INVALID NULL pointer.
 */
GRAN_API gran_status gran_get_profile(const gran_system *sys, gran_profile *out);

/**
 * @brief Start the profile (see gran_get_profile()) again from zero.
 * @param[in,out] sys The system.
 * @return ::GRAN_OK on success.
 * @retval GRAN_ERR_INVALID NULL handle.
 * @retval GRAN_ERR_STATE   Called from the post-force callback.
 */
GRAN_API gran_status gran_reset_profile(gran_system *sys);

/** @} */

/* ------------------------------------------------------------------------------------ */
/** @name Input and output
 * LAMMPS data files in, LAMMPS text dumps and VTK files out (see @ref io "Input and
 * output"). Particles read from a data file keep their LAMMPS id and type. Files are
 * written atomically: to a temporary file in the same directory, flushed to disk, then
 * renamed over the target, so that a reader sees the old file or the new one, never a
 * part. The temporary file is named `PATH.tmp.PID` (with `.N` added if another thread
 * holds that name); it is created with mode 0666 less the umask and removed if the write
 * fails. The writers may be called from the post-force
 * callback. */
/** @{ */

/**
 * @brief Add the particles of a LAMMPS data file of atom style `sphere` (or `granular`,
 *        which has the same columns). All-or-nothing.
 *
 * The first line is a title and is skipped. The header may give `N atoms`,
 * `N atom types`, `xlo xhi`, `ylo yhi` and `zlo zhi` (LAMMPS's default bounds are
 * -0.5 0.5); counts of bonds, angles and the like must be 0, and tilted (triclinic)
 * boxes are refused. The sections read are `Atoms`, one line per atom
 * `id type diameter density x y z [ix iy iz]`, and `Velocities`, one line per atom
 * `id vx vy vz wx wy wz` (zero without it); a `Masses` section is skipped, since the mass
 * comes from the density. A comment after `Atoms` (`Atoms # sphere`) must name `sphere` or
 * `granular`. `#` starts a comment anywhere; blank lines are ignored.
 *
 * The box: without one, the header's bounds become the box, with every axis non-periodic
 * (call gran_set_box() first for periodic axes). With one, the header's bounds must equal
 * it exactly, and its periodicity applies.
 *
 * Each atom becomes a sphere of radius diameter/2 and mass density pi/6 diameter^3,
 * computed as LAMMPS read_data does. On a periodic axis the position is wrapped into the
 * box as LAMMPS does, and the image count is the file's flag plus the periods wrapped,
 * so that the unwrapped position is x + i L. On a non-periodic axis the flag must be 0
 * (LAMMPS resets it to 0 with a warning) and x must lie in [lo, hi]. Particles are added
 * in ascending LAMMPS id order, so that libgran ids follow LAMMPS ids; each keeps its
 * LAMMPS id (gran_find_lammps_id(), gran_get_lammps_ids()) and its type (gran_get_types()).
 * Numbers are read independently of the C locale.
 * @param[in,out] sys   The system.
 * @param[in]      path  The data file.
 * @param[out]     added Receives the number of particles added (0 on failure), or NULL.
 * @return ::GRAN_OK on success.
 * @retval GRAN_ERR_INVALID NULL handle or @p path.
 * @retval GRAN_ERR_IO      The file cannot be read; the message names it and the reason.
 * @retval GRAN_ERR_FORMAT  Malformed content; the message gives the line number. Among
 *                          others: a line with the wrong number of fields or a field that
 *                          is not a number, a non-finite value, diameter or density <= 0,
 *                          an id < 1 or given twice, a type < 1 or above `atom types`,
 *                          fewer or more lines in a section than the header's atoms, a
 *                          Velocities id not in Atoms, or a particle outside the box on a
 *                          non-periodic axis.
 * @retval GRAN_ERR_STATE   The header's bounds differ from the box already set, a LAMMPS
 *                          id is already held by a particle of the system, or called from
 *                          the post-force callback.
 * @retval GRAN_ERR_RANGE   The system would exceed 2^27 particles.
 * @retval GRAN_ERR_NOMEM   Allocation failed.
 */
GRAN_API gran_status gran_read_lammps_data(gran_system *sys, const char *path, size_t *added);

/**
 * @brief The libgran id of the particle with a LAMMPS id. Takes time proportional to the
 *        number of particles; for many, read gran_get_lammps_ids() once.
 * @param[in]  sys       The system.
 * @param[in]  lammps_id The id in the data file.
 * @param[out] id        Receives the libgran id.
 * @return ::GRAN_OK on success.
 * @retval GRAN_ERR_INVALID NULL pointer.
 * @retval GRAN_ERR_RANGE   No particle has this LAMMPS id (@p id is left unchanged).
 */
GRAN_API gran_status gran_find_lammps_id(const gran_system *sys, int64_t lammps_id,
                                         int64_t *id);

/**
 * @brief Every particle's LAMMPS id, in ascending (libgran) id order; -1 for particles
 *        that did not come from a data file.
 * @param[in]  sys The system.
 * @param[out] out Buffer of @p n values.
 * @param[in]  n   Capacity in particles.
 * @return ::GRAN_OK on success.
 * @retval GRAN_ERR_INVALID NULL pointer.
 * @retval GRAN_ERR_RANGE   @p n < gran_count().
 */
GRAN_API gran_status gran_get_lammps_ids(const gran_system *sys, int64_t *out, size_t n);

/**
 * @brief Write the current state as one frame of a LAMMPS text dump.
 *
 * The frame is `ITEM: TIMESTEP` (gran_current_step()), `ITEM: NUMBER OF ATOMS`,
 * `ITEM: BOX BOUNDS` with `pp` for periodic axes and `ff` for the others and lo hi per axis,
 * then `ITEM: ATOMS id type radius x y z vx vy vz omegax omegay omegaz fx fy fz`, one line
 * per particle in ascending libgran id order. The id is the particle's LAMMPS id if it
 * came from a data file, else its libgran id + 1, since LAMMPS ids start at 1 (the two
 * may collide when a system mixes both). Positions are wrapped (as gran_get_positions()),
 * forces are those of the last evaluation (as gran_get_forces()), and doubles are written
 * with `%.17g`, which reads back to the same bits. LAMMPS tools (OVITO, VMD, Pizza.py)
 * read the file as a dump of style custom.
 * @param[in] sys    The system.
 * @param[in] path   The file.
 * @param[in] append 0 to replace the file, 1 to add a frame at its end (a missing file is
 *                   created). Appending copies the old frames into the temporary file,
 *                   so its cost grows with the file.
 * @return ::GRAN_OK on success.
 * @retval GRAN_ERR_INVALID NULL handle or @p path, or @p append not 0/1.
 * @retval GRAN_ERR_STATE   The box has not been set.
 * @retval GRAN_ERR_IO      The file cannot be written (or, to append, read); the message
 *                          names it and the reason. The target is left as it was.
 * @retval GRAN_ERR_NOMEM   Allocation failed.
 */
GRAN_API gran_status gran_write_lammps_dump(const gran_system *sys, const char *path,
                                            int append);

/**
 * @brief Write the particles as a VTK XML PolyData file (`.vtp`, ASCII), for ParaView or
 *        VisIt.
 *
 * One point per particle in ascending id order, at its wrapped position, each a vertex
 * cell, with point data `id` (Int64, the libgran id), `type` (Int32), `radius`,
 * `velocity`, `angular_velocity` and `force` (Float64; vectors of 3 components). In
 * ParaView, glyph the points as spheres scaled by `radius`.
 * @param[in] sys  The system.
 * @param[in] path The file.
 * @return ::GRAN_OK on success.
 * @retval GRAN_ERR_INVALID NULL handle or @p path.
 * @retval GRAN_ERR_IO      The file cannot be written; the message names it and the
 *                          reason. The target is left as it was.
 * @retval GRAN_ERR_NOMEM   Allocation failed.
 */
GRAN_API gran_status gran_write_vtk(const gran_system *sys, const char *path);

/**
 * @brief Write the walls, where they are now, as VTK XML PolyData (`.vtp`, ASCII) clipped
 *        to the region [@p lo, @p hi].
 *
 * A plane becomes the rectangle where it cuts the region (nothing if it misses it). A
 * cylinder becomes a tube of 64 flat sides along its axis from lo to hi on that axis,
 * each side two triangles; its cross-section is not clipped. Cell data `wall` (Int32)
 * gives each cell's wall id. Infinite walls need a finite region: the box is a natural
 * choice.
 * @param[in] sys  The system.
 * @param[in] path The file.
 * @param[in] lo   Low corner, 3 finite values.
 * @param[in] hi   High corner, 3 finite values, each > @p lo.
 * @return ::GRAN_OK on success.
 * @retval GRAN_ERR_INVALID NULL pointer, non-finite corner, or hi <= lo on an axis.
 * @retval GRAN_ERR_IO      The file cannot be written; the message names it and the
 *                          reason. The target is left as it was.
 * @retval GRAN_ERR_NOMEM   Allocation failed.
 */
GRAN_API gran_status gran_write_vtk_walls(const gran_system *sys, const char *path,
                                          const double lo[3], const double hi[3]);

/** @} */

/* ------------------------------------------------------------------------------------ */
/** @name Checkpoints
 * A checkpoint holds everything that affects the system's future: particles with their
 * ids, types, frozen flags and last forces; all parameters; walls with their motion; the
 * shear history of every contact with particles and walls; the neighbor list as it
 * stands; external forces; contact tracking with its energy budget; the step count and
 * the time. A system loaded from it continues bit for bit as the saved one would have.
 * Only the callbacks (post-force and progress) are not saved: install them again after
 * loading.
 *
 * The format is binary, with a format version, the writer's byte order and a checksum;
 * it is read on machines of the same byte order. Loading a corrupt, truncated,
 * wrong-version or wrong-byte-order checkpoint fails with ::GRAN_ERR_FORMAT and a message
 * saying which. */
/** @{ */

/**
 * @brief Save a checkpoint to a file, atomically.
 *
 * The checkpoint is written to a temporary file next to @p path, flushed to disk, and
 * renamed over @p path: a reader, or a crash in the middle, sees the old file or the new
 * one, never a mix. On failure nothing is left behind.
 * @param[in] sys  The system.
 * @param[in] path File to write.
 * @return ::GRAN_OK on success.
 * @retval GRAN_ERR_INVALID NULL handle or path.
 * @retval GRAN_ERR_STATE   Called from the post-force callback (the step is half done).
 * @retval GRAN_ERR_IO      The file could not be written (the message has the reason).
 * @retval GRAN_ERR_NOMEM   Allocation failed.
 */
GRAN_API gran_status gran_save(const gran_system *sys, const char *path);

/**
 * @brief Create a system from a checkpoint file.
 *
 * As with SQLite's open, @p out receives a system even when loading fails (unless memory
 * runs out): an empty one whose gran_last_error() says what was wrong. Destroy it with
 * gran_destroy() either way.
 * @param[in]  path File to read.
 * @param[out] out  Receives the new system, or NULL if not even an empty one could be made.
 * @return ::GRAN_OK on success.
 * @retval GRAN_ERR_INVALID NULL @p path or @p out.
 * @retval GRAN_ERR_IO      The file could not be read.
 * @retval GRAN_ERR_FORMAT  Not a checkpoint, or corrupt, truncated, of another format
 *                          version or another byte order.
 * @retval GRAN_ERR_NOMEM   Allocation failed.
 */
GRAN_API gran_status gran_load(const char *path, gran_system **out);

/**
 * @brief Save a checkpoint into a caller's buffer, for codes that keep their own.
 *
 * With @p buffer NULL and @p capacity 0, only @p size is set: the bytes needed.
 * @param[in]  sys      The system.
 * @param[out] buffer   Receives the checkpoint, or NULL.
 * @param[in]  capacity Capacity of @p buffer in bytes.
 * @param[out] size     Receives the checkpoint's size in bytes (also on ::GRAN_ERR_RANGE).
 * @return ::GRAN_OK on success.
 * @retval GRAN_ERR_INVALID NULL handle or @p size, or NULL @p buffer with capacity > 0.
 * @retval GRAN_ERR_RANGE   @p capacity is smaller than the checkpoint.
 * @retval GRAN_ERR_STATE   Called from the post-force callback.
 * @retval GRAN_ERR_NOMEM   Allocation failed.
 */
GRAN_API gran_status gran_save_buffer(const gran_system *sys, void *buffer, size_t capacity,
                                      size_t *size);

/**
 * @brief Create a system from a checkpoint in memory; as gran_load() otherwise. The
 *        buffer is only read, and may be freed after the call.
 * @param[in]  buffer The checkpoint.
 * @param[in]  size   Its size in bytes.
 * @param[out] out    Receives the new system (see gran_load()).
 * @return ::GRAN_OK on success.
 * @retval GRAN_ERR_INVALID NULL @p out, or NULL @p buffer with @p size > 0.
 * @retval GRAN_ERR_FORMAT  Not a valid checkpoint (the message says why).
 * @retval GRAN_ERR_NOMEM   Allocation failed.
 */
GRAN_API gran_status gran_load_buffer(const void *buffer, size_t size, gran_system **out);

/** @} */

/* ------------------------------------------------------------------------------------ */
/** @name Walls
 * Granular walls, as LAMMPS `fix wall/gran`: the particle-particle contact law with the
 * wall as a body of infinite mass and infinite radius. The effective mass of a
 * particle-wall contact is the particle's mass, the Hertz effective radius is the
 * particle's radius, and for ::GRAN_HERTZIAN the distance d is the particle's diameter.
 * Each particle-wall contact keeps its own shear history. A wall uses the particle-particle
 * law, as set at each step, until gran_set_wall_pair_style() gives it its own;
 * gran_set_limit_damping() applies to all walls. Frozen particles do not touch walls.
 * Wall ids are 0, 1, 2, ... in the order walls are added. */
/** @{ */

/**
 * @brief Add an infinite plane normal to an axis.
 *
 * With @p side = +1 particles live on the high side of the plane (a floor, like LAMMPS
 * `wall/gran ... zplane lo NULL`); with -1 on the low side (a ceiling, `zplane NULL hi`).
 * A particle touches the plane when the distance of its center from the plane is at most
 * its radius.
 * @param[in,out] sys      The system.
 * @param[in]      axis     Normal axis: 0 (x), 1 (y) or 2 (z).
 * @param[in]      position Coordinate of the plane along @p axis.
 * @param[in]      side     +1 or -1, as above.
 * @param[out]     wall_id  Receives the new wall's id, or NULL.
 * @return ::GRAN_OK on success.
 * @retval GRAN_ERR_INVALID NULL handle, @p axis not 0-2, @p side not +1/-1, or a
 *                          non-finite @p position.
 * @retval GRAN_ERR_STATE   Called from the post-force callback.
 * @retval GRAN_ERR_NOMEM   Allocation failed.
 */
GRAN_API gran_status gran_add_wall_plane(gran_system *sys, int axis, double position,
                                         int side, int *wall_id);

/**
 * @brief Add an infinite cylinder along an axis, with the particles inside.
 *
 * (@p c1, @p c2) is the center in the other two coordinates in cyclic order: (y, z) for
 * axis 0, (z, x) for axis 1, (x, y) for axis 2. Axis 2 with center (0, 0) has the
 * geometry of LAMMPS `wall/gran ... zcylinder radius`, and the Hooke models agree with it
 * to round-off; for the Hertz models libgran ignores the wall's curvature (the effective
 * radius is the particle's), where LAMMPS uses one.
 * @param[in,out] sys     The system.
 * @param[in]      axis    The cylinder's axis: 0, 1 or 2.
 * @param[in]      c1      First center coordinate.
 * @param[in]      c2      Second center coordinate.
 * @param[in]      radius  Radius, > 0.
 * @param[out]     wall_id Receives the new wall's id, or NULL.
 * @return ::GRAN_OK on success.
 * @retval GRAN_ERR_INVALID NULL handle, @p axis not 0-2, non-finite center, or
 *                          @p radius <= 0 or non-finite.
 * @retval GRAN_ERR_STATE   Called from the post-force callback.
 * @retval GRAN_ERR_NOMEM   Allocation failed.
 */
GRAN_API gran_status gran_add_wall_cylinder(gran_system *sys, int axis, double c1, double c2,
                                            double radius, int *wall_id);

/**
 * @brief Number of walls.
 * @param[in] sys The system; NULL gives 0.
 * @return The wall count.
 */
GRAN_API size_t gran_wall_count(const gran_system *sys);

/**
 * @brief Give a wall its own contact law, as gran_set_pair_style() does for pairs.
 *
 * Tangential parameters revert to their defaults (kt = 2/7 kn, gamma_t = gamma_n/2) until
 * gran_set_wall_tangential() overrides them. Changing the wall's model between one with
 * shear history and one without clears that wall's history.
 * @param[in,out] sys      The system.
 * @param[in]      wall_id  The wall.
 * @param[in]      model    Contact law.
 * @param[in]      kn       Normal stiffness, > 0.
 * @param[in]      gamma_n  Normal damping, >= 0.
 * @param[in]      xmu      Friction coefficient, >= 0.
 * @param[in]      dampflag 1 for tangential damping, 0 for none.
 * @return ::GRAN_OK on success.
 * @retval GRAN_ERR_INVALID NULL handle or a parameter out of its domain.
 * @retval GRAN_ERR_RANGE   Unknown wall id.
 * @retval GRAN_ERR_STATE   Called from the post-force callback.
 */
GRAN_API gran_status gran_set_wall_pair_style(gran_system *sys, int wall_id, gran_model model,
                                              double kn, double gamma_n, double xmu,
                                              int dampflag);

/**
 * @brief Override a wall's tangential stiffness and damping.
 *
 * The wall must have its own law (gran_set_wall_pair_style()). dampflag 0 still zeroes
 * gamma_t.
 * @param[in,out] sys     The system.
 * @param[in]      wall_id The wall.
 * @param[in]      kt      Tangential stiffness, >= 0.
 * @param[in]      gamma_t Tangential damping, >= 0.
 * @return ::GRAN_OK on success.
 * @retval GRAN_ERR_INVALID NULL handle or a parameter out of its domain.
 * @retval GRAN_ERR_RANGE   Unknown wall id.
 * @retval GRAN_ERR_STATE   The wall has no law of its own, or called from the callback.
 */
GRAN_API gran_status gran_set_wall_tangential(gran_system *sys, int wall_id, double kt,
                                              double gamma_t);

/**
 * @brief Oscillate a wall: displacement A - A cos(2 pi t / period) along @p axis, and
 *        velocity (2 pi A / period) sin(2 pi t / period), t counted from this call.
 *
 * Along a plane's normal the plane moves; along any other axis (or a cylinder's own axis)
 * the wall only slides, and its surface velocity acts through friction, as in LAMMPS
 * `wiggle`. An amplitude of 0 stops the motion where it is. The wiggle adds to any shear.
 * @param[in,out] sys       The system.
 * @param[in]      wall_id   The wall.
 * @param[in]      axis      0, 1 or 2.
 * @param[in]      amplitude A, finite.
 * @param[in]      period    > 0.
 * @return ::GRAN_OK on success.
 * @retval GRAN_ERR_INVALID NULL handle, @p axis not 0-2, non-finite @p amplitude, or
 *                          @p period <= 0 or non-finite.
 * @retval GRAN_ERR_RANGE   Unknown wall id.
 * @retval GRAN_ERR_STATE   Called from the post-force callback.
 */
GRAN_API gran_status gran_set_wall_wiggle(gran_system *sys, int wall_id, int axis,
                                          double amplitude, double period);

/**
 * @brief Move a wall's surface tangentially at a constant speed.
 *
 * For a plane, @p axis must lie in the plane: the plane slides along it at @p velocity
 * (LAMMPS `shear`). For a cylinder, @p axis must be the cylinder's own axis: the cylinder
 * turns about it with surface speed @p velocity, counterclockwise (right-handed about the
 * axis) for positive values; LAMMPS's `zcylinder` shear turns the other way. Velocity 0
 * stops the shear.
 * @param[in,out] sys      The system.
 * @param[in]      wall_id  The wall.
 * @param[in]      axis     0, 1 or 2, as above.
 * @param[in]      velocity Surface speed, finite.
 * @return ::GRAN_OK on success.
 * @retval GRAN_ERR_INVALID NULL handle, @p axis not 0-2 or not allowed for this wall, or
 *                          non-finite @p velocity.
 * @retval GRAN_ERR_RANGE   Unknown wall id.
 * @retval GRAN_ERR_STATE   Called from the post-force callback.
 */
GRAN_API gran_status gran_set_wall_shear(gran_system *sys, int wall_id, int axis,
                                         double velocity);

/**
 * @brief The total force that particles exerted on a wall in the last force evaluation.
 * @param[in]  sys     The system.
 * @param[in]  wall_id The wall.
 * @param[out] f       Receives the force (3 values); zero before the first step.
 * @return ::GRAN_OK on success.
 * @retval GRAN_ERR_INVALID NULL pointer.
 * @retval GRAN_ERR_RANGE   Unknown wall id.
 */
GRAN_API gran_status gran_get_wall_force(const gran_system *sys, int wall_id, double f[3]);

/**
 * @brief A wall's displacement from where it was added, and its translational velocity,
 *        both at the current time (a wiggle's; a shear is a surface motion and not
 *        included).
 * @param[in]  sys          The system.
 * @param[in]  wall_id      The wall.
 * @param[out] displacement Receives 3 values, or NULL.
 * @param[out] velocity     Receives 3 values, or NULL.
 * @return ::GRAN_OK on success.
 * @retval GRAN_ERR_INVALID NULL handle.
 * @retval GRAN_ERR_RANGE   Unknown wall id.
 */
GRAN_API gran_status gran_get_wall_motion(const gran_system *sys, int wall_id,
                                          double displacement[3], double velocity[3]);

/** @} */
/* ------------------------------------------------------------------------------------ */
/** @name Insertion, removal and types */
/** @{ */

/**
 * @brief Insert up to @p n spheres at random, non-overlapping places in a region (as
 *        LAMMPS `fix pour` does in one go). All-or-nothing on failure.
 *
 * Each sphere lies wholly inside the box [@p lo, @p hi] and, on non-periodic axes, inside
 * the system's box; it overlaps no existing particle (periodic images included), no
 * sphere placed before it, and no wall. Radii are uniform in [@p rmin, @p rmax]. Each
 * sphere gets up to 1000 random tries; when one fails that many, the region is taken as
 * full and insertion stops; it also stops at the limit of 2^27 particles. The result
 * depends only on the arguments and the system's
 * state: the same seed gives the same spheres. Expected cost O(n), through a cell grid.
 * @param[in,out] sys      The system; its box must be set.
 * @param[in]      lo       Low corner of the region.
 * @param[in]      hi       High corner, > @p lo on every axis.
 * @param[in]      n        Number of spheres wanted.
 * @param[in]      rmin     Smallest radius, > 0.
 * @param[in]      rmax     Largest radius, >= @p rmin.
 * @param[in]      density  Density of every sphere, > 0.
 * @param[in]      v        Velocity of every sphere (3 values), or NULL for zero.
 * @param[in]      seed     Random seed.
 * @param[out]     ids      Receives the new ids (room for @p n), or NULL.
 * @param[out]     inserted Receives how many were inserted, or NULL.
 * @return ::GRAN_OK on success, even when fewer than @p n fit.
 * @retval GRAN_ERR_INVALID NULL handle or corner, non-finite value, @p hi <= @p lo on an
 *                          axis, @p rmin <= 0, @p rmax < @p rmin, @p density <= 0, or a
 *                          region with no room for a sphere of radius @p rmax.
 * @retval GRAN_ERR_STATE   The box has not been set, or called from the callback.
 * @retval GRAN_ERR_NOMEM   Allocation failed.
 */
GRAN_API gran_status gran_insert_random(gran_system *sys, const double lo[3], const double hi[3],
                                        size_t n, double rmin, double rmax, double density,
                                        const double v[3], uint64_t seed, int64_t *ids,
                                        size_t *inserted);

/**
 * @brief Remove particles by id. All-or-nothing.
 *
 * Ids are never reused and the other particles keep theirs. The contact history of the
 * removed particles is dropped; nothing else changes.
 * @param[in,out] sys The system.
 * @param[in]      n   Number of ids (0 is allowed and does nothing).
 * @param[in]      ids The ids, each once (NULL when @p n is 0).
 * @return ::GRAN_OK on success.
 * @retval GRAN_ERR_INVALID NULL pointer, or an id given twice.
 * @retval GRAN_ERR_RANGE   An id that names no particle.
 * @retval GRAN_ERR_STATE   Called from the post-force callback.
 */
GRAN_API gran_status gran_remove_particles(gran_system *sys, size_t n, const int64_t *ids);

/**
 * @brief Remove every particle, frozen or not, whose center (wrapped into the box) lies in
 *        [@p lo, @p hi) on all three axes: a hopper's outlet, for example.
 * @param[in,out] sys     The system.
 * @param[in]      lo      Low corner; -INFINITY is allowed.
 * @param[in]      hi      High corner, > @p lo on every axis; INFINITY is allowed.
 * @param[out]     removed Receives how many were removed, or NULL.
 * @return ::GRAN_OK on success.
 * @retval GRAN_ERR_INVALID NULL handle or corner, NaN, or @p hi <= @p lo on an axis.
 * @retval GRAN_ERR_STATE   Called from the post-force callback.
 */
GRAN_API gran_status gran_remove_in_region(gran_system *sys, const double lo[3],
                                           const double hi[3], size_t *removed);

/**
 * @brief Set every particle's integer type (a label, as LAMMPS atom types; default 0).
 * @param[in,out] sys   The system.
 * @param[in]      types n types in ascending id order.
 * @param[in]      n     Must equal gran_count().
 * @return ::GRAN_OK on success.
 * @retval GRAN_ERR_INVALID NULL pointer.
 * @retval GRAN_ERR_RANGE   @p n differs from gran_count().
 * @retval GRAN_ERR_STATE   Called from the post-force callback.
 */
GRAN_API gran_status gran_set_types(gran_system *sys, const int32_t *types, size_t n);

/**
 * @brief Particle types.
 * @param[in]  sys   The system.
 * @param[out] types Buffer of @p n values.
 * @param[in]  n     Capacity in particles.
 * @return ::GRAN_OK on success.
 * @retval GRAN_ERR_INVALID NULL pointer.
 * @retval GRAN_ERR_RANGE   @p n < gran_count().
 */
GRAN_API gran_status gran_get_types(const gran_system *sys, int32_t *types, size_t n);

/**
 * @brief Freeze or release every particle that has a type now, as gran_set_frozen() does
 *        for one. Particles given the type later are not affected.
 * @param[in,out] sys    The system.
 * @param[in]      type   The type.
 * @param[in]      frozen 1 to freeze, 0 to release.
 * @return ::GRAN_OK on success.
 * @retval GRAN_ERR_INVALID NULL handle or @p frozen not 0/1.
 * @retval GRAN_ERR_RANGE   No particle has this type.
 * @retval GRAN_ERR_STATE   Called from the post-force callback.
 */
GRAN_API gran_status gran_set_frozen_type(gran_system *sys, int32_t type, int frozen);

/** @} */
/* ------------------------------------------------------------------------------------ */
/** @name External forces and the post-force callback
 * For coupling: a CFD code sets drag with gran_set_external(), or adds it from a callback. */
/** @{ */

/**
 * @brief Hold a force and torque on every particle, added at every force evaluation until
 *        changed or cleared. All-or-nothing. Frozen particles ignore theirs.
 *
 * The next gran_step() then starts with a force evaluation, so that its first half kick
 * takes the new forces; it keeps the neighbor list, so a coupled code may change the
 * forces before every step at the cost of about one more evaluation per step.
 * @param[in,out] sys    The system.
 * @param[in]      f      3n forces in ascending id order, or NULL for zero.
 * @param[in]      torque 3n torques in ascending id order, or NULL for zero.
 * @param[in]      n      Must equal gran_count().
 * @return ::GRAN_OK on success.
 * @retval GRAN_ERR_INVALID NULL handle or a non-finite value.
 * @retval GRAN_ERR_RANGE   @p n differs from gran_count().
 * @retval GRAN_ERR_STATE   Called from the post-force callback.
 * @retval GRAN_ERR_NOMEM   Allocation failed.
 */
GRAN_API gran_status gran_set_external(gran_system *sys, const double *f, const double *torque,
                                       size_t n);

/**
 * @brief Remove the external forces and torques set by gran_set_external().
 * @param[in,out] sys The system.
 * @return ::GRAN_OK on success.
 * @retval GRAN_ERR_INVALID NULL handle.
 * @retval GRAN_ERR_STATE   Called from the post-force callback.
 */
GRAN_API gran_status gran_clear_external(gran_system *sys);

/**
 * @brief A function called after every force evaluation.
 *
 * It sees positions at the new step, velocities at the half step (as the forces do), and
 * forces so far; gran_current_step() and gran_current_time() still count the steps
 * completed, so during step n + 1 they give n and its time. It may call the getters and gran_add_forces(); any other call that
 * changes the system returns ::GRAN_ERR_STATE.
 * @param sys  The system being stepped.
 * @param user The pointer given to gran_set_post_force_callback().
 * @return 0 to go on; anything else ends gran_step() after the current step, which returns
 *         ::GRAN_ERR_CALLBACK.
 */
typedef int (*gran_post_force_fn)(gran_system *sys, void *user);

/**
 * @brief Install (or, with NULL, remove) the post-force callback.
 *
 * It is called once per step, after the contact, gravity and external forces are summed
 * and before the second half kick; and also after the setup evaluation with which a call
 * to gran_step() begins after a change of state.
 * @param[in,out] sys  The system.
 * @param[in]      fn   The callback, or NULL.
 * @param[in]      user Passed to @p fn unchanged.
 * @return ::GRAN_OK on success.
 * @retval GRAN_ERR_INVALID NULL handle.
 * @retval GRAN_ERR_STATE   Called from the callback.
 */
GRAN_API gran_status gran_set_post_force_callback(gran_system *sys, gran_post_force_fn fn,
                                                  void *user);

/**
 * @brief Add forces and torques to the current force evaluation; only from the post-force
 *        callback. All-or-nothing. Frozen particles ignore theirs.
 * @param[in,out] sys    The system.
 * @param[in]      f      3n forces in ascending id order, or NULL.
 * @param[in]      torque 3n torques in ascending id order, or NULL.
 * @param[in]      n      Must equal gran_count().
 * @return ::GRAN_OK on success.
 * @retval GRAN_ERR_INVALID NULL handle or a non-finite value.
 * @retval GRAN_ERR_RANGE   @p n differs from gran_count().
 * @retval GRAN_ERR_STATE   Not called from the post-force callback.
 */
GRAN_API gran_status gran_add_forces(gran_system *sys, const double *f, const double *torque,
                                     size_t n);

/** @brief What a progress callback is told. */
typedef struct gran_progress {
    int64_t step;          /**< Steps completed since creation (gran_current_step()). */
    int64_t call_step;     /**< Steps completed in the current gran_step() call. */
    int64_t call_steps;    /**< Steps the current gran_step() call was asked for. */
    double time;           /**< Simulated time (gran_current_time()). */
    double kinetic;        /**< Kinetic energy, translational plus rotational. */
    size_t contacts;       /**< Particle pairs in contact (gran_contact_count()). */
    double particle_steps_per_second; /**< Speed since the previous report (or since the
                                           call began), particles times steps per
                                           wall-clock second. */
} gran_progress;

/**
 * @brief A function told how a run is going, every so many steps.
 * @param progress Where the run stands; valid only during the call.
 * @param user     The pointer given to gran_set_progress_callback().
 * @return 0 to go on; anything else ends gran_step(), which returns ::GRAN_ERR_CALLBACK.
 */
typedef int (*gran_progress_fn)(const gran_progress *progress, void *user);

/**
 * @brief Install (or, with NULL, remove) a progress callback, for progress bars and
 *        thermo tables.
 *
 * It is called after each step whose number (gran_current_step()) is a multiple of
 * @p every, and after the last step of each gran_step() call, when the state is that of
 * a complete step. It may call the getters; calls that change the system return
 * ::GRAN_ERR_STATE. Installing it does not change the results of a run.
 * @param[in,out] sys   The system.
 * @param[in]      fn    The callback, or NULL.
 * @param[in]      every Steps between reports, >= 1.
 * @param[in]      user  Passed to @p fn unchanged.
 * @return ::GRAN_OK on success.
 * @retval GRAN_ERR_INVALID NULL handle, or @p every < 1.
 * @retval GRAN_ERR_STATE   Called from a callback.
 */
GRAN_API gran_status gran_set_progress_callback(gran_system *sys, gran_progress_fn fn,
                                                int64_t every, void *user);

/** @} */
/* ------------------------------------------------------------------------------------ */
/** @name Contacts, energy budget and stress
 * These report the last force evaluation, and need contact tracking turned on before it
 * (gran_track_contacts()). */
/** @{ */

/**
 * @brief Record every contact at each force evaluation, and keep the energy budget.
 *
 * Needed by gran_get_contacts(), gran_get_stress() and gran_get_energy_budget(). Off by
 * default because it costs time at every step: about half as much again in a dense
 * flow (`make bench`). Turning it on starts the budget afresh; the records appear with
 * the next force evaluation.
 * @param[in,out] sys The system.
 * @param[in]      on  1 to track, 0 to stop.
 * @return ::GRAN_OK on success.
 * @retval GRAN_ERR_INVALID NULL handle or @p on not 0/1.
 * @retval GRAN_ERR_STATE   Called from the post-force callback.
 */
GRAN_API gran_status gran_track_contacts(gran_system *sys, int on);

/** @brief What the second body of a contact is. */
typedef enum gran_contact_kind {
    GRAN_CONTACT_PARTICLE = 0, /**< Another particle: gran_contact::j is its id. */
    GRAN_CONTACT_WALL = 1      /**< A wall: gran_contact::j is its wall id. */
} gran_contact_kind;

/**
 * @brief One contact at the last force evaluation. Fixed layout: 2 int64, 2 int32, then
 *        doubles, 248 bytes with no padding.
 *
 * The force on i is force = normal_elastic + normal_damping + tangential_elastic +
 * tangential_damping, up to rounding; j (a particle) gets -force. Summed over contacts,
 * force, torque_i and torque_j give the contact part of gran_get_forces() and
 * gran_get_torques(), up to the rounding of the order of summation.
 */
typedef struct gran_contact {
    int64_t i;                    /**< Id of the particle. For pairs, the lower id. */
    int64_t j;                    /**< Id of the other particle, or the wall id. */
    int32_t kind;                 /**< A ::gran_contact_kind. */
    int32_t sliding;              /**< 1 if |Ft| was capped at xmu |Fn| (Coulomb sliding). */
    double overlap;               /**< delta = Ri + Rj - r (or Ri - distance to the wall). */
    double normal[3];             /**< Unit normal, from j (or the wall) to i. */
    double force[3];              /**< Total force on i, as summed into its force. */
    double normal_elastic[3];     /**< f kn delta n. */
    double normal_damping[3];     /**< -f meff gamma_n v_n (limited with limit_damping). */
    double tangential_elastic[3]; /**< -f kt s, after the Coulomb cap. */
    double tangential_damping[3]; /**< -f meff gamma_t v_t (all of Ft for gran/hooke). */
    double torque_i[3];           /**< Torque on i. */
    double torque_j[3];           /**< Torque on j (zero for a wall). */
    double shear[3];              /**< Shear history s, oriented with the normal. */
} gran_contact;

/**
 * @brief Every contact of the last force evaluation, ordered by (kind, i, j): particle
 *        pairs first, then particle-wall contacts.
 *
 * With @p out NULL and @p capacity 0, only @p count is set.
 * @param[in]  sys      The system.
 * @param[out] out      Buffer of @p capacity records, or NULL.
 * @param[in]  capacity Capacity of @p out.
 * @param[out] count    Receives the number of contacts (also on ::GRAN_ERR_RANGE).
 * @return ::GRAN_OK on success.
 * @retval GRAN_ERR_INVALID NULL handle or @p count, or NULL @p out with capacity > 0.
 * @retval GRAN_ERR_RANGE   @p capacity is smaller than the number of contacts.
 * @retval GRAN_ERR_STATE   Contact tracking is off, or no force evaluation since it was
 *                          turned on.
 */
GRAN_API gran_status gran_get_contacts(const gran_system *sys, gran_contact *out,
                                       size_t capacity, size_t *count);

/**
 * @brief The shear history of a particle pair, oriented for the normal from @p j to @p i:
 *        swapping the ids negates it. Zero if the pair is not in contact.
 * @param[in]  sys   The system.
 * @param[in]  i     One particle id.
 * @param[in]  j     The other, != @p i.
 * @param[out] shear Receives 3 values.
 * @return ::GRAN_OK on success.
 * @retval GRAN_ERR_INVALID NULL pointer, or @p i == @p j.
 * @retval GRAN_ERR_RANGE   Unknown id.
 */
GRAN_API gran_status gran_get_contact_history(const gran_system *sys, int64_t i, int64_t j,
                                              double shear[3]);

/**
 * @brief Set the shear history of a particle pair, for the next step (a coupler's or a
 *        user's own restart). Orientation as in gran_get_contact_history().
 *
 * If the pair does not touch at the next force evaluation, its history is erased as any
 * open contact's is.
 * @param[in,out] sys   The system.
 * @param[in]      i     One particle id.
 * @param[in]      j     The other, != @p i.
 * @param[in]      shear 3 finite values.
 * @return ::GRAN_OK on success.
 * @retval GRAN_ERR_INVALID NULL pointer, @p i == @p j, or a non-finite value.
 * @retval GRAN_ERR_RANGE   Unknown id.
 * @retval GRAN_ERR_STATE   The pair style keeps no history (::GRAN_HOOKE), or called from
 *                          the callback.
 * @retval GRAN_ERR_NOMEM   Allocation failed.
 */
GRAN_API gran_status gran_set_contact_history(gran_system *sys, int64_t i, int64_t j,
                                              const double shear[3]);

/**
 * @brief The shear history of a particle-wall contact (normal from the wall to the
 *        particle); zero if they do not touch.
 * @param[in]  sys     The system.
 * @param[in]  id      Particle id.
 * @param[in]  wall_id Wall id.
 * @param[out] shear   Receives 3 values.
 * @return ::GRAN_OK on success.
 * @retval GRAN_ERR_INVALID NULL pointer.
 * @retval GRAN_ERR_RANGE   Unknown particle or wall id.
 */
GRAN_API gran_status gran_get_wall_contact_history(const gran_system *sys, int64_t id,
                                                   int wall_id, double shear[3]);

/**
 * @brief Set the shear history of a particle-wall contact, for the next step.
 * @param[in,out] sys     The system.
 * @param[in]      id      Particle id.
 * @param[in]      wall_id Wall id.
 * @param[in]      shear   3 finite values.
 * @return ::GRAN_OK on success.
 * @retval GRAN_ERR_INVALID NULL pointer or a non-finite value.
 * @retval GRAN_ERR_RANGE   Unknown particle or wall id.
 * @retval GRAN_ERR_STATE   The wall's law keeps no history, or called from the callback.
 */
GRAN_API gran_status gran_set_wall_contact_history(gran_system *sys, int64_t id, int wall_id,
                                                   const double shear[3]);

/**
 * @brief The energy budget since contact tracking was turned on (see docs/energy.md).
 *
 * With E0 the total at the start, the balance is
 *   kinetic + elastic + gravitational + dissipated - work = E0 + injected,
 * and #gran_energy::balance_error is its left side minus its right side.
 */
typedef struct gran_energy {
    double kinetic_translational;  /**< Sum of 1/2 m v^2. */
    double kinetic_rotational;     /**< Sum of 1/2 I omega^2. */
    double elastic_normal;         /**< Stored in contact overlaps (closed form per model). */
    double elastic_tangential;     /**< Stored in tangential springs, 1/2 f kt |s|^2. */
    double gravitational;          /**< -sum m g . (x - x_start), unwrapped positions. */
    double dissipated_normal;      /**< Cumulative, by normal damping. */
    double dissipated_tangential;  /**< Cumulative, by tangential damping while contacts
                                        stick. */
    double dissipated_sliding;     /**< Cumulative, by Coulomb sliding: the work of the
                                        capped tangential force against the slip. */
    double dissipated_numerical;   /**< Cumulative energy the contact springs took from the
                                        particles beyond what they store and what sliding
                                        took: the timestep's error, and for the Hertz models
                                        also the change of tangential stiffness with
                                        overlap. Negative when energy is created. */
    double work_walls;             /**< Cumulative work done on particles by moving walls. */
    double work_external;          /**< Cumulative work of gran_set_external() and
                                        gran_add_forces() forces and torques. */
    double injected;               /**< Energy changed between steps by the caller: particles
                                        added or removed, state set, walls added, ...;
                                        and by a step cut short (see gran_step()). */
    double initial;                /**< E0: kinetic + elastic at the start. */
    double balance_error;          /**< The balance's left side minus its right side. */
} gran_energy;

/**
 * @brief The energy budget, as of the last step.
 * @param[in]  sys The system.
 * @param[out] e   Receives the budget.
 * @return ::GRAN_OK on success.
 * @retval GRAN_ERR_INVALID NULL pointer.
 * @retval GRAN_ERR_STATE   Contact tracking is off, or no force evaluation since it was
 *                          turned on.
 */
GRAN_API gran_status gran_get_energy_budget(const gran_system *sys, gran_energy *e);

/**
 * @brief The system's pressure tensor, kinetic plus contact virial, as LAMMPS
 *        `compute pressure` reports it: compression positive, the negative of the Cauchy
 *        stress.
 *
 * P_ab = (sum_i m_i v_ia v_ib + sum_contacts r_a F_b) / V, with r = x_i - x_j (the
 * periodic image as the contact sees it), F the force on i, and V the box volume. The
 * order is xx, yy, zz, xy, xz, yz. Particle-wall forces are external and not included.
 * @param[in]  sys The system.
 * @param[out] s   Receives 6 values.
 * @return ::GRAN_OK on success.
 * @retval GRAN_ERR_INVALID NULL pointer.
 * @retval GRAN_ERR_STATE   Contact tracking is off, or no force evaluation since it was
 *                          turned on.
 */
GRAN_API gran_status gran_get_stress(const gran_system *sys, double s[6]);

/** @} */

#ifdef __cplusplus
}
#endif

#endif /* GRAN_H */
