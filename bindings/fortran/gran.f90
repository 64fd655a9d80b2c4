!> gran.f90: Fortran 2008 binding of libgran (module `gran`), over the C ABI in gran.h.
!>
!> Conventions of this binding
!> - Handles: type(gran_system_t). There is NO finalizer: call gran_destroy(sys) yourself.
!>   (A finalizer would double-free after an intrinsic copy `b = a` of a handle.)
!>   gran_destroy nulls the handle and is idempotent; any call on a destroyed or never
!>   created handle returns GRAN_ERR_INVALID (the C library sees NULL) and never crashes.
!> - Errors: every fallible wrapper takes optional trailing `stat` and `errmsg`, as
!>   ALLOCATE does. With `stat` present, stat = GRAN_OK (0) on success, else the status,
!>   and errmsg (if present) receives the message (left unchanged on success). With `stat`
!>   absent, a failure writes "libgran: <function>: <message>" to stderr and ERROR STOPs.
!>   Shape errors are caught here before calling C and give GRAN_ERR_INVALID; their
!>   message is only in errmsg (gran_last_error(sys) still holds the library's last one).
!> - Arrays are Fortran-shaped: vectors x(3,n), scalars r(n), ids integer(c_int64_t) ids(n),
!>   images integer(c_int32_t) image(3,n); n is taken from the array sizes. Getters need
!>   size(x,2) >= gran_count(sys) and fill the first gran_count(sys) columns.
!> - Flags: periodic(3), frozen, limit_damping and track_contacts' on are Fortran LOGICAL.
!>   dampflag stays an INTEGER 0/1, as in the LAMMPS pair_style command.
!> - Ids are integer(c_int64_t); gran_step accepts a default or 64-bit integer count.
!>   Types are integer(c_int32_t) types(n). Axes are numbered as in C, 0 (x) to 2 (z), and
!>   wall ids count up from 0 (default INTEGER both).
!> - Contact records and the energy budget are the bind(c) types gran_contact_t and
!>   gran_energy_t; gran_get_contacts allocates its result to the number of contacts.
!> - The post-force callback is a bind(c) function with the abstract interface
!>   gran_post_force_fn, user data a type(c_ptr) (e.g. c_loc of a target); inside it,
!>   gran_callback_system(sys) is the handle for the getters and gran_add_forces. The
!>   progress callback is one with the interface gran_progress_fn, told a gran_progress_t.
!> - File names (checkpoints, LAMMPS data files, dumps, VTK files) ignore trailing blanks.
module gran
    use, intrinsic :: iso_c_binding
    use, intrinsic :: iso_fortran_env, only: error_unit
    implicit none
    private

    ! ---- public constants ----------------------------------------------------------
    integer(c_int), parameter, public :: GRAN_VERSION_MAJOR = 0
    integer(c_int), parameter, public :: GRAN_VERSION_MINOR = 3
    integer(c_int), parameter, public :: GRAN_VERSION_PATCH = 13
    !> The C macro GRAN_VERSION_NUMBER, renamed: Fortran names are case-insensitive and
    !> gran_version_number() is the function giving the linked library's number.
    integer(c_int), parameter, public :: GRAN_BINDING_VERSION_NUMBER = &
        GRAN_VERSION_MAJOR * 10000 + GRAN_VERSION_MINOR * 100 + GRAN_VERSION_PATCH

    integer(c_int), parameter, public :: GRAN_OK = 0
    integer(c_int), parameter, public :: GRAN_ERR_INVALID = 1
    integer(c_int), parameter, public :: GRAN_ERR_NOMEM = 2
    integer(c_int), parameter, public :: GRAN_ERR_STATE = 3
    integer(c_int), parameter, public :: GRAN_ERR_RANGE = 4
    integer(c_int), parameter, public :: GRAN_ERR_IO = 5
    integer(c_int), parameter, public :: GRAN_ERR_FORMAT = 6
    integer(c_int), parameter, public :: GRAN_ERR_UNSTABLE = 7
    integer(c_int), parameter, public :: GRAN_ERR_INTERNAL = 8
    integer(c_int), parameter, public :: GRAN_ERR_CALLBACK = 9

    integer(c_int), parameter, public :: GRAN_HOOKE = 0
    integer(c_int), parameter, public :: GRAN_HOOKE_HISTORY = 1
    integer(c_int), parameter, public :: GRAN_HERTZ_HISTORY = 2
    integer(c_int), parameter, public :: GRAN_HERTZIAN = 3

    integer(c_int), parameter, public :: GRAN_CONTACT_PARTICLE = 0
    integer(c_int), parameter, public :: GRAN_CONTACT_WALL = 1

    !> struct gran_contact: one contact of the last force evaluation, as in gran.h (248
    !> bytes). kind is GRAN_CONTACT_PARTICLE (j is a particle id; for pairs i < j) or
    !> GRAN_CONTACT_WALL (j is the wall id); force (on i; a particle j gets -force) is the
    !> sum of the four parts; normal is the unit vector from j to i.
    type, bind(c), public :: gran_contact_t
        integer(c_int64_t) :: i, j
        integer(c_int32_t) :: kind, sliding
        real(c_double) :: overlap
        real(c_double) :: normal(3), force(3)
        real(c_double) :: normal_elastic(3), normal_damping(3)
        real(c_double) :: tangential_elastic(3), tangential_damping(3)
        real(c_double) :: torque_i(3), torque_j(3), shear(3)
    end type gran_contact_t

    !> struct gran_energy: the energy budget, as in gran.h. The balance is
    !> kinetic + elastic + gravitational + dissipated - work = initial + injected;
    !> balance_error is its left side minus its right side.
    type, bind(c), public :: gran_energy_t
        real(c_double) :: kinetic_translational, kinetic_rotational
        real(c_double) :: elastic_normal, elastic_tangential, gravitational
        real(c_double) :: dissipated_normal, dissipated_tangential, dissipated_sliding
        real(c_double) :: dissipated_numerical
        real(c_double) :: work_walls, work_external, injected, initial, balance_error
    end type gran_energy_t

    !> struct gran_profile: where the time of gran_step calls went, in wall-clock seconds.
    type, bind(c), public :: gran_profile_t
        integer(c_int64_t) :: steps, neighbor_builds
        real(c_double) :: pair_seconds, neighbor_seconds, integrate_seconds, other_seconds
    end type gran_profile_t

    !> The post-force callback (gran_post_force_fn), called after every force evaluation
    !> of gran_step: write it as a bind(c) function with this interface. sys is the system
    !> being stepped (gran_callback_system(sys) gives a handle to it, for the getters and
    !> gran_add_forces), user the pointer given to gran_set_post_force_callback. Return 0
    !> to go on; anything else ends gran_step after the current step with
    !> GRAN_ERR_CALLBACK. Pass stat to the calls it makes: an error stop here would end
    !> the program from inside the C library.
    abstract interface
        function gran_post_force_fn(sys, user) bind(c) result(r)
            import :: c_ptr, c_int
            type(c_ptr), value :: sys, user
            integer(c_int) :: r
        end function gran_post_force_fn
    end interface
    public :: gran_post_force_fn

    !> struct gran_progress: where a run stands, as told to the progress callback. step
    !> counts the steps since creation (gran_current_step), call_step and call_steps those
    !> done in and asked of the current gran_step call; kinetic is translational plus
    !> rotational energy, contacts the pairs in contact (gran_contact_count), and
    !> particle_steps_per_second the speed since the previous report (or the call's start).
    type, bind(c), public :: gran_progress_t
        integer(c_int64_t) :: step, call_step, call_steps
        real(c_double) :: time, kinetic
        integer(c_size_t) :: contacts
        real(c_double) :: particle_steps_per_second
    end type gran_progress_t

    !> The progress callback (gran_progress_fn): write it as a bind(c) function with this
    !> interface. progress is valid only during the call; user is the pointer given to
    !> gran_set_progress_callback. Return 0 to go on; anything else ends gran_step with
    !> GRAN_ERR_CALLBACK. As in the post-force callback, pass stat to the calls it makes.
    abstract interface
        function gran_progress_fn(progress, user) bind(c) result(r)
            import :: c_ptr, c_int, gran_progress_t
            type(gran_progress_t), intent(in) :: progress
            type(c_ptr), value :: user
            integer(c_int) :: r
        end function gran_progress_fn
    end interface
    public :: gran_progress_fn

    !> Opaque handle to one system. Default-initialized to "no system".
    type, public :: gran_system_t
        private
        type(c_ptr) :: ptr = c_null_ptr
    end type gran_system_t

    ! ---- public procedures ---------------------------------------------------------
    public :: gran_create, gran_destroy, gran_associated
    public :: gran_last_error, gran_status_string, gran_version_string, gran_version_number
    public :: gran_set_box, gran_set_timestep, gran_set_gravity, gran_set_skin
    public :: gran_set_pair_style, gran_set_pair_style_name, gran_set_tangential
    public :: gran_set_limit_damping, gran_model_from_name, gran_model_name, gran_set_threads
    public :: gran_add_particles, gran_set_frozen, gran_get_frozen, gran_count
    public :: gran_set_positions, gran_set_velocities, gran_set_omegas
    public :: gran_step, gran_current_step, gran_current_time
    public :: gran_get_ids, gran_get_positions, gran_get_images, gran_get_velocities
    public :: gran_get_omegas, gran_get_forces, gran_get_torques, gran_get_radii
    public :: gran_get_masses, gran_get_energy, gran_contact_count, gran_neighbor_count
    public :: gran_get_profile, gran_reset_profile
    public :: gran_read_lammps_data, gran_find_lammps_id, gran_get_lammps_ids
    public :: gran_write_lammps_dump, gran_write_vtk, gran_write_vtk_walls
    public :: gran_save, gran_load, gran_save_buffer, gran_load_buffer
    public :: gran_add_wall_plane, gran_add_wall_cylinder, gran_wall_count
    public :: gran_set_wall_pair_style, gran_set_wall_pair_style_name, gran_set_wall_tangential
    public :: gran_set_wall_wiggle, gran_set_wall_shear, gran_get_wall_force, gran_get_wall_motion
    public :: gran_insert_random, gran_remove_particles, gran_remove_in_region
    public :: gran_set_types, gran_get_types, gran_set_frozen_type
    public :: gran_set_external, gran_clear_external, gran_set_post_force_callback
    public :: gran_add_forces, gran_callback_system, gran_set_progress_callback
    public :: gran_track_contacts, gran_get_contacts, gran_get_contact_history
    public :: gran_set_contact_history, gran_get_wall_contact_history
    public :: gran_set_wall_contact_history, gran_get_energy_budget, gran_get_stress

    !> gran_set_pair_style(sys, model, kn, gamma_n, xmu, dampflag [, stat, errmsg]):
    !> model is GRAN_HOOKE... or a LAMMPS style name such as 'gran/hooke/history'.
    interface gran_set_pair_style
        module procedure set_pair_style_id, gran_set_pair_style_name
    end interface gran_set_pair_style

    !> gran_step(sys, nsteps [, stat, errmsg]) with nsteps default or 64-bit integer.
    interface gran_step
        module procedure step_i64, step_i32
    end interface gran_step

    !> gran_set_wall_pair_style(sys, wall_id, model, kn, gamma_n, xmu, dampflag [, stat,
    !> errmsg]): model is GRAN_HOOKE... or a LAMMPS style name, as for gran_set_pair_style.
    interface gran_set_wall_pair_style
        module procedure set_wall_pair_style_id, gran_set_wall_pair_style_name
    end interface gran_set_wall_pair_style

    ! ---- the C functions -----------------------------------------------------------
    interface
        function c_strlen(s) bind(c, name='strlen') result(n)
            import :: c_ptr, c_size_t
            type(c_ptr), value :: s
            integer(c_size_t) :: n
        end function
        function c_gran_create(out) bind(c, name='gran_create') result(st)
            import :: c_ptr, c_int
            type(c_ptr), intent(out) :: out
            integer(c_int) :: st
        end function
        subroutine c_gran_destroy(sys) bind(c, name='gran_destroy')
            import :: c_ptr
            type(c_ptr), value :: sys
        end subroutine
        function c_gran_last_error(sys) bind(c, name='gran_last_error') result(s)
            import :: c_ptr
            type(c_ptr), value :: sys
            type(c_ptr) :: s
        end function
        function c_gran_status_string(st) bind(c, name='gran_status_string') result(s)
            import :: c_ptr, c_int
            integer(c_int), value :: st
            type(c_ptr) :: s
        end function
        function c_gran_version_string() bind(c, name='gran_version_string') result(s)
            import :: c_ptr
            type(c_ptr) :: s
        end function
        function c_gran_version_number() bind(c, name='gran_version_number') result(v)
            import :: c_int
            integer(c_int) :: v
        end function
        function c_gran_set_box(sys, lo, hi, periodic) bind(c, name='gran_set_box') result(st)
            import :: c_ptr, c_int, c_double
            type(c_ptr), value :: sys
            real(c_double), intent(in) :: lo(3), hi(3)
            integer(c_int), intent(in) :: periodic(3)
            integer(c_int) :: st
        end function
        function c_gran_set_timestep(sys, dt) bind(c, name='gran_set_timestep') result(st)
            import :: c_ptr, c_int, c_double
            type(c_ptr), value :: sys
            real(c_double), value :: dt
            integer(c_int) :: st
        end function
        function c_gran_set_gravity(sys, g) bind(c, name='gran_set_gravity') result(st)
            import :: c_ptr, c_int, c_double
            type(c_ptr), value :: sys
            real(c_double), intent(in) :: g(3)
            integer(c_int) :: st
        end function
        function c_gran_set_skin(sys, skin) bind(c, name='gran_set_skin') result(st)
            import :: c_ptr, c_int, c_double
            type(c_ptr), value :: sys
            real(c_double), value :: skin
            integer(c_int) :: st
        end function
        function c_gran_set_pair_style(sys, model, kn, gamma_n, xmu, dampflag) &
                bind(c, name='gran_set_pair_style') result(st)
            import :: c_ptr, c_int, c_double
            type(c_ptr), value :: sys
            integer(c_int), value :: model, dampflag
            real(c_double), value :: kn, gamma_n, xmu
            integer(c_int) :: st
        end function
        function c_gran_set_tangential(sys, kt, gamma_t) &
                bind(c, name='gran_set_tangential') result(st)
            import :: c_ptr, c_int, c_double
            type(c_ptr), value :: sys
            real(c_double), value :: kt, gamma_t
            integer(c_int) :: st
        end function
        function c_gran_set_limit_damping(sys, on) &
                bind(c, name='gran_set_limit_damping') result(st)
            import :: c_ptr, c_int
            type(c_ptr), value :: sys
            integer(c_int), value :: on
            integer(c_int) :: st
        end function
        function c_gran_model_from_name(name, model) &
                bind(c, name='gran_model_from_name') result(st)
            import :: c_char, c_int
            character(kind=c_char), intent(in) :: name(*)
            integer(c_int), intent(inout) :: model
            integer(c_int) :: st
        end function
        function c_gran_model_name(model) bind(c, name='gran_model_name') result(s)
            import :: c_ptr, c_int
            integer(c_int), value :: model
            type(c_ptr) :: s
        end function
        function c_gran_set_threads(sys, n) bind(c, name='gran_set_threads') result(st)
            import :: c_ptr, c_int
            type(c_ptr), value :: sys
            integer(c_int), value :: n
            integer(c_int) :: st
        end function
        function c_gran_add_particles(sys, n, x, v, omega, radius, density, ids) &
                bind(c, name='gran_add_particles') result(st)
            import :: c_ptr, c_int, c_size_t
            type(c_ptr), value :: sys, x, v, omega, radius, density, ids
            integer(c_size_t), value :: n
            integer(c_int) :: st
        end function
        function c_gran_set_frozen(sys, id, frozen) bind(c, name='gran_set_frozen') result(st)
            import :: c_ptr, c_int, c_int64_t
            type(c_ptr), value :: sys
            integer(c_int64_t), value :: id
            integer(c_int), value :: frozen
            integer(c_int) :: st
        end function
        function c_gran_get_frozen(sys, id, frozen) bind(c, name='gran_get_frozen') result(st)
            import :: c_ptr, c_int, c_int64_t
            type(c_ptr), value :: sys
            integer(c_int64_t), value :: id
            integer(c_int), intent(inout) :: frozen
            integer(c_int) :: st
        end function
        function c_gran_count(sys) bind(c, name='gran_count') result(n)
            import :: c_ptr, c_size_t
            type(c_ptr), value :: sys
            integer(c_size_t) :: n
        end function
        ! gran_set_positions / velocities / omegas and the double getters share a shape:
        ! (sys, double *buf, size_t n); they are bound through a c_ptr to the buffer.
        function c_gran_set_positions(sys, x, n) bind(c, name='gran_set_positions') result(st)
            import :: c_ptr, c_int, c_size_t
            type(c_ptr), value :: sys, x
            integer(c_size_t), value :: n
            integer(c_int) :: st
        end function
        function c_gran_set_velocities(sys, x, n) &
                bind(c, name='gran_set_velocities') result(st)
            import :: c_ptr, c_int, c_size_t
            type(c_ptr), value :: sys, x
            integer(c_size_t), value :: n
            integer(c_int) :: st
        end function
        function c_gran_set_omegas(sys, x, n) bind(c, name='gran_set_omegas') result(st)
            import :: c_ptr, c_int, c_size_t
            type(c_ptr), value :: sys, x
            integer(c_size_t), value :: n
            integer(c_int) :: st
        end function
        function c_gran_step(sys, nsteps) bind(c, name='gran_step') result(st)
            import :: c_ptr, c_int, c_int64_t
            type(c_ptr), value :: sys
            integer(c_int64_t), value :: nsteps
            integer(c_int) :: st
        end function
        function c_gran_current_step(sys) bind(c, name='gran_current_step') result(n)
            import :: c_ptr, c_int64_t
            type(c_ptr), value :: sys
            integer(c_int64_t) :: n
        end function
        function c_gran_current_time(sys) bind(c, name='gran_current_time') result(t)
            import :: c_ptr, c_double
            type(c_ptr), value :: sys
            real(c_double) :: t
        end function
        function c_gran_get_ids(sys, b, n) bind(c, name='gran_get_ids') result(st)
            import :: c_ptr, c_int, c_size_t
            type(c_ptr), value :: sys, b
            integer(c_size_t), value :: n
            integer(c_int) :: st
        end function
        function c_gran_get_positions(sys, b, n) bind(c, name='gran_get_positions') result(st)
            import :: c_ptr, c_int, c_size_t
            type(c_ptr), value :: sys, b
            integer(c_size_t), value :: n
            integer(c_int) :: st
        end function
        function c_gran_get_images(sys, b, n) bind(c, name='gran_get_images') result(st)
            import :: c_ptr, c_int, c_size_t
            type(c_ptr), value :: sys, b
            integer(c_size_t), value :: n
            integer(c_int) :: st
        end function
        function c_gran_get_velocities(sys, b, n) &
                bind(c, name='gran_get_velocities') result(st)
            import :: c_ptr, c_int, c_size_t
            type(c_ptr), value :: sys, b
            integer(c_size_t), value :: n
            integer(c_int) :: st
        end function
        function c_gran_get_omegas(sys, b, n) bind(c, name='gran_get_omegas') result(st)
            import :: c_ptr, c_int, c_size_t
            type(c_ptr), value :: sys, b
            integer(c_size_t), value :: n
            integer(c_int) :: st
        end function
        function c_gran_get_forces(sys, b, n) bind(c, name='gran_get_forces') result(st)
            import :: c_ptr, c_int, c_size_t
            type(c_ptr), value :: sys, b
            integer(c_size_t), value :: n
            integer(c_int) :: st
        end function
        function c_gran_get_torques(sys, b, n) bind(c, name='gran_get_torques') result(st)
            import :: c_ptr, c_int, c_size_t
            type(c_ptr), value :: sys, b
            integer(c_size_t), value :: n
            integer(c_int) :: st
        end function
        function c_gran_get_radii(sys, b, n) bind(c, name='gran_get_radii') result(st)
            import :: c_ptr, c_int, c_size_t
            type(c_ptr), value :: sys, b
            integer(c_size_t), value :: n
            integer(c_int) :: st
        end function
        function c_gran_get_masses(sys, b, n) bind(c, name='gran_get_masses') result(st)
            import :: c_ptr, c_int, c_size_t
            type(c_ptr), value :: sys, b
            integer(c_size_t), value :: n
            integer(c_int) :: st
        end function
        function c_gran_get_energy(sys, ket, ker) bind(c, name='gran_get_energy') result(st)
            import :: c_ptr, c_int, c_double
            type(c_ptr), value :: sys
            real(c_double), intent(inout) :: ket, ker ! keep the zeros set before a failure
            integer(c_int) :: st
        end function
        function c_gran_contact_count(sys) bind(c, name='gran_contact_count') result(n)
            import :: c_ptr, c_size_t
            type(c_ptr), value :: sys
            integer(c_size_t) :: n
        end function
        function c_gran_neighbor_count(sys) bind(c, name='gran_neighbor_count') result(n)
            import :: c_ptr, c_size_t
            type(c_ptr), value :: sys
            integer(c_size_t) :: n
        end function
        function c_gran_get_profile(sys, p) bind(c, name='gran_get_profile') result(st)
            import :: c_ptr, c_int, gran_profile_t
            type(c_ptr), value :: sys
            type(gran_profile_t), intent(inout) :: p
            integer(c_int) :: st
        end function
        function c_gran_reset_profile(sys) bind(c, name='gran_reset_profile') result(st)
            import :: c_ptr, c_int
            type(c_ptr), value :: sys
            integer(c_int) :: st
        end function
        ! ---- input and output
        function c_gran_read_lammps_data(sys, path, added) &
                bind(c, name='gran_read_lammps_data') result(st)
            import :: c_ptr, c_char, c_int, c_size_t
            type(c_ptr), value :: sys
            character(kind=c_char), intent(in) :: path(*)
            integer(c_size_t), intent(inout) :: added
            integer(c_int) :: st
        end function
        function c_gran_find_lammps_id(sys, lammps_id, id) bind(c, name='gran_find_lammps_id') &
                result(st)
            import :: c_ptr, c_int, c_int64_t
            type(c_ptr), value :: sys
            integer(c_int64_t), value :: lammps_id
            integer(c_int64_t), intent(inout) :: id ! unchanged on failure
            integer(c_int) :: st
        end function
        function c_gran_get_lammps_ids(sys, b, n) bind(c, name='gran_get_lammps_ids') result(st)
            import :: c_ptr, c_int, c_size_t
            type(c_ptr), value :: sys, b
            integer(c_size_t), value :: n
            integer(c_int) :: st
        end function
        function c_gran_write_lammps_dump(sys, path, append) &
                bind(c, name='gran_write_lammps_dump') result(st)
            import :: c_ptr, c_char, c_int
            type(c_ptr), value :: sys
            character(kind=c_char), intent(in) :: path(*)
            integer(c_int), value :: append
            integer(c_int) :: st
        end function
        function c_gran_write_vtk(sys, path) bind(c, name='gran_write_vtk') result(st)
            import :: c_ptr, c_char, c_int
            type(c_ptr), value :: sys
            character(kind=c_char), intent(in) :: path(*)
            integer(c_int) :: st
        end function
        function c_gran_write_vtk_walls(sys, path, lo, hi) bind(c, name='gran_write_vtk_walls') &
                result(st)
            import :: c_ptr, c_char, c_int, c_double
            type(c_ptr), value :: sys
            character(kind=c_char), intent(in) :: path(*)
            real(c_double), intent(in) :: lo(3), hi(3)
            integer(c_int) :: st
        end function
        ! ---- checkpoints
        function c_gran_save(sys, path) bind(c, name='gran_save') result(st)
            import :: c_ptr, c_char, c_int
            type(c_ptr), value :: sys
            character(kind=c_char), intent(in) :: path(*)
            integer(c_int) :: st
        end function
        function c_gran_load(path, out) bind(c, name='gran_load') result(st)
            import :: c_ptr, c_char, c_int
            character(kind=c_char), intent(in) :: path(*)
            type(c_ptr), intent(out) :: out
            integer(c_int) :: st
        end function
        function c_gran_save_buffer(sys, buffer, capacity, size) &
                bind(c, name='gran_save_buffer') result(st)
            import :: c_ptr, c_int, c_size_t
            type(c_ptr), value :: sys, buffer
            integer(c_size_t), value :: capacity
            integer(c_size_t), intent(out) :: size
            integer(c_int) :: st
        end function
        function c_gran_load_buffer(buffer, size, out) bind(c, name='gran_load_buffer') &
                result(st)
            import :: c_ptr, c_int, c_int8_t, c_size_t
            integer(c_int8_t), intent(in) :: buffer(*)
            integer(c_size_t), value :: size
            type(c_ptr), intent(out) :: out
            integer(c_int) :: st
        end function
        ! ---- walls
        function c_gran_add_wall_plane(sys, axis, position, side, wall_id) &
                bind(c, name='gran_add_wall_plane') result(st)
            import :: c_ptr, c_int, c_double
            type(c_ptr), value :: sys
            integer(c_int), value :: axis, side
            real(c_double), value :: position
            integer(c_int), intent(inout) :: wall_id ! unchanged on failure
            integer(c_int) :: st
        end function
        function c_gran_add_wall_cylinder(sys, axis, c1, c2, radius, wall_id) &
                bind(c, name='gran_add_wall_cylinder') result(st)
            import :: c_ptr, c_int, c_double
            type(c_ptr), value :: sys
            integer(c_int), value :: axis
            real(c_double), value :: c1, c2, radius
            integer(c_int), intent(inout) :: wall_id ! unchanged on failure
            integer(c_int) :: st
        end function
        function c_gran_wall_count(sys) bind(c, name='gran_wall_count') result(n)
            import :: c_ptr, c_size_t
            type(c_ptr), value :: sys
            integer(c_size_t) :: n
        end function
        function c_gran_set_wall_pair_style(sys, wall_id, model, kn, gamma_n, xmu, dampflag) &
                bind(c, name='gran_set_wall_pair_style') result(st)
            import :: c_ptr, c_int, c_double
            type(c_ptr), value :: sys
            integer(c_int), value :: wall_id, model, dampflag
            real(c_double), value :: kn, gamma_n, xmu
            integer(c_int) :: st
        end function
        function c_gran_set_wall_tangential(sys, wall_id, kt, gamma_t) &
                bind(c, name='gran_set_wall_tangential') result(st)
            import :: c_ptr, c_int, c_double
            type(c_ptr), value :: sys
            integer(c_int), value :: wall_id
            real(c_double), value :: kt, gamma_t
            integer(c_int) :: st
        end function
        function c_gran_set_wall_wiggle(sys, wall_id, axis, amplitude, period) &
                bind(c, name='gran_set_wall_wiggle') result(st)
            import :: c_ptr, c_int, c_double
            type(c_ptr), value :: sys
            integer(c_int), value :: wall_id, axis
            real(c_double), value :: amplitude, period
            integer(c_int) :: st
        end function
        function c_gran_set_wall_shear(sys, wall_id, axis, velocity) &
                bind(c, name='gran_set_wall_shear') result(st)
            import :: c_ptr, c_int, c_double
            type(c_ptr), value :: sys
            integer(c_int), value :: wall_id, axis
            real(c_double), value :: velocity
            integer(c_int) :: st
        end function
        function c_gran_get_wall_force(sys, wall_id, f) bind(c, name='gran_get_wall_force') &
                result(st)
            import :: c_ptr, c_int, c_double
            type(c_ptr), value :: sys
            integer(c_int), value :: wall_id
            real(c_double), intent(out) :: f(3)
            integer(c_int) :: st
        end function
        function c_gran_get_wall_motion(sys, wall_id, d, v) &
                bind(c, name='gran_get_wall_motion') result(st)
            import :: c_ptr, c_int, c_double
            type(c_ptr), value :: sys
            integer(c_int), value :: wall_id
            real(c_double), intent(out) :: d(3), v(3)
            integer(c_int) :: st
        end function
        ! ---- insertion, removal, types
        function c_gran_insert_random(sys, lo, hi, n, rmin, rmax, density, v, seed, ids, &
                inserted) bind(c, name='gran_insert_random') result(st)
            import :: c_ptr, c_int, c_double, c_size_t, c_int64_t
            type(c_ptr), value :: sys, v, ids
            real(c_double), intent(in) :: lo(3), hi(3)
            integer(c_size_t), value :: n
            real(c_double), value :: rmin, rmax, density
            integer(c_int64_t), value :: seed ! uint64_t in C: the same bits
            integer(c_size_t), intent(inout) :: inserted
            integer(c_int) :: st
        end function
        function c_gran_remove_particles(sys, n, ids) bind(c, name='gran_remove_particles') &
                result(st)
            import :: c_ptr, c_int, c_size_t
            type(c_ptr), value :: sys, ids
            integer(c_size_t), value :: n
            integer(c_int) :: st
        end function
        function c_gran_remove_in_region(sys, lo, hi, removed) &
                bind(c, name='gran_remove_in_region') result(st)
            import :: c_ptr, c_int, c_double, c_size_t
            type(c_ptr), value :: sys
            real(c_double), intent(in) :: lo(3), hi(3)
            integer(c_size_t), intent(inout) :: removed
            integer(c_int) :: st
        end function
        function c_gran_set_types(sys, types, n) bind(c, name='gran_set_types') result(st)
            import :: c_ptr, c_int, c_size_t
            type(c_ptr), value :: sys, types
            integer(c_size_t), value :: n
            integer(c_int) :: st
        end function
        function c_gran_get_types(sys, types, n) bind(c, name='gran_get_types') result(st)
            import :: c_ptr, c_int, c_size_t
            type(c_ptr), value :: sys, types
            integer(c_size_t), value :: n
            integer(c_int) :: st
        end function
        function c_gran_set_frozen_type(sys, ptype, frozen) &
                bind(c, name='gran_set_frozen_type') result(st)
            import :: c_ptr, c_int, c_int32_t
            type(c_ptr), value :: sys
            integer(c_int32_t), value :: ptype
            integer(c_int), value :: frozen
            integer(c_int) :: st
        end function
        ! ---- external forces and the post-force callback
        function c_gran_set_external(sys, f, torque, n) bind(c, name='gran_set_external') &
                result(st)
            import :: c_ptr, c_int, c_size_t
            type(c_ptr), value :: sys, f, torque
            integer(c_size_t), value :: n
            integer(c_int) :: st
        end function
        function c_gran_clear_external(sys) bind(c, name='gran_clear_external') result(st)
            import :: c_ptr, c_int
            type(c_ptr), value :: sys
            integer(c_int) :: st
        end function
        function c_gran_set_post_force_callback(sys, fn, user) &
                bind(c, name='gran_set_post_force_callback') result(st)
            import :: c_ptr, c_funptr, c_int
            type(c_ptr), value :: sys, user
            type(c_funptr), value :: fn
            integer(c_int) :: st
        end function
        function c_gran_add_forces(sys, f, torque, n) bind(c, name='gran_add_forces') result(st)
            import :: c_ptr, c_int, c_size_t
            type(c_ptr), value :: sys, f, torque
            integer(c_size_t), value :: n
            integer(c_int) :: st
        end function
        function c_gran_set_progress_callback(sys, fn, every, user) &
                bind(c, name='gran_set_progress_callback') result(st)
            import :: c_ptr, c_funptr, c_int, c_int64_t
            type(c_ptr), value :: sys, user
            type(c_funptr), value :: fn
            integer(c_int64_t), value :: every
            integer(c_int) :: st
        end function
        ! ---- contacts, energy budget, stress
        function c_gran_track_contacts(sys, on) bind(c, name='gran_track_contacts') result(st)
            import :: c_ptr, c_int
            type(c_ptr), value :: sys
            integer(c_int), value :: on
            integer(c_int) :: st
        end function
        function c_gran_get_contacts(sys, out, capacity, count) &
                bind(c, name='gran_get_contacts') result(st)
            import :: c_ptr, c_int, c_size_t
            type(c_ptr), value :: sys, out
            integer(c_size_t), value :: capacity
            integer(c_size_t), intent(inout) :: count
            integer(c_int) :: st
        end function
        ! gran_get/set_contact_history share (sys, int64 i, int64 j, double shear[3])
        function c_gran_get_contact_history(sys, i, j, shear) &
                bind(c, name='gran_get_contact_history') result(st)
            import :: c_ptr, c_int, c_int64_t, c_double
            type(c_ptr), value :: sys
            integer(c_int64_t), value :: i, j
            real(c_double), intent(out) :: shear(3)
            integer(c_int) :: st
        end function
        function c_gran_set_contact_history(sys, i, j, shear) &
                bind(c, name='gran_set_contact_history') result(st)
            import :: c_ptr, c_int, c_int64_t, c_double
            type(c_ptr), value :: sys
            integer(c_int64_t), value :: i, j
            real(c_double), intent(in) :: shear(3)
            integer(c_int) :: st
        end function
        function c_gran_get_wall_contact_history(sys, id, wall_id, shear) &
                bind(c, name='gran_get_wall_contact_history') result(st)
            import :: c_ptr, c_int, c_int64_t, c_double
            type(c_ptr), value :: sys
            integer(c_int64_t), value :: id
            integer(c_int), value :: wall_id
            real(c_double), intent(out) :: shear(3)
            integer(c_int) :: st
        end function
        function c_gran_set_wall_contact_history(sys, id, wall_id, shear) &
                bind(c, name='gran_set_wall_contact_history') result(st)
            import :: c_ptr, c_int, c_int64_t, c_double
            type(c_ptr), value :: sys
            integer(c_int64_t), value :: id
            integer(c_int), value :: wall_id
            real(c_double), intent(in) :: shear(3)
            integer(c_int) :: st
        end function
        function c_gran_get_energy_budget(sys, e) bind(c, name='gran_get_energy_budget') &
                result(st)
            import :: c_ptr, c_int, gran_energy_t
            type(c_ptr), value :: sys
            type(gran_energy_t), intent(inout) :: e
            integer(c_int) :: st
        end function
        function c_gran_get_stress(sys, s) bind(c, name='gran_get_stress') result(st)
            import :: c_ptr, c_int, c_double
            type(c_ptr), value :: sys
            real(c_double), intent(out) :: s(6)
            integer(c_int) :: st
        end function
    end interface

contains

    ! ---- helpers -------------------------------------------------------------------

    !> Copy a NUL-terminated C string into a Fortran string ('' for NULL).
    function c2f(p) result(s)
        type(c_ptr), intent(in) :: p
        character(len=:), allocatable :: s
        character(kind=c_char), pointer :: chars(:)
        integer :: i, n
        if (.not. c_associated(p)) then
            s = ''
            return
        end if
        n = int(c_strlen(p))
        call c_f_pointer(p, chars, [n])
        allocate (character(len=n) :: s)
        do i = 1, n
            s(i:i) = chars(i)
        end do
    end function c2f

    !> Report status st of function fname: set stat/errmsg, or error stop.
    subroutine finish(st, fname, msg, stat, errmsg)
        integer(c_int), intent(in) :: st
        character(len=*), intent(in) :: fname, msg
        integer, intent(out), optional :: stat
        character(len=*), intent(inout), optional :: errmsg
        if (present(stat)) stat = int(st)
        if (st == GRAN_OK) return
        if (present(stat)) then
            if (present(errmsg)) errmsg = msg
            return
        end if
        write (error_unit, '(a)') 'libgran: '//fname//': '//msg
        error stop
    end subroutine finish

    !> Report the status of a C call, taking the message from the library.
    subroutine check(sys, st, fname, stat, errmsg)
        type(gran_system_t), intent(in) :: sys
        integer(c_int), intent(in) :: st
        character(len=*), intent(in) :: fname
        integer, intent(out), optional :: stat
        character(len=*), intent(inout), optional :: errmsg
        if (st == GRAN_OK) then
            call finish(st, fname, '', stat, errmsg)
        else
            call finish(st, fname, c2f(c_gran_last_error(sys%ptr)), stat, errmsg)
        end if
    end subroutine check

    !> Checks size(a,1) == 3 for a vector array; returns .false. after reporting.
    logical function shape_ok(a1, n, expect_n, fname, argname, stat, errmsg)
        integer, intent(in) :: a1, n, expect_n
        character(len=*), intent(in) :: fname, argname
        integer, intent(out), optional :: stat
        character(len=*), intent(inout), optional :: errmsg
        character(len=32) :: b1, b2
        shape_ok = .true.
        if (a1 /= 3) then
            write (b1, '(i0)') a1
            call finish(GRAN_ERR_INVALID, fname, argname//' must have shape (3,n), but size('// &
                argname//',1) is '//trim(b1), stat, errmsg)
            shape_ok = .false.
        else if (expect_n >= 0 .and. n /= expect_n) then
            write (b1, '(i0)') n
            write (b2, '(i0)') expect_n
            call finish(GRAN_ERR_INVALID, fname, argname//' has '//trim(b1)// &
                ' particles but x has '//trim(b2)//'; all arrays must describe the same n', &
                stat, errmsg)
            shape_ok = .false.
        end if
    end function shape_ok

    !> Reports a wrong number of elements of a small fixed-size argument.
    logical function len_ok(n, expect, fname, argname, stat, errmsg)
        integer, intent(in) :: n, expect
        character(len=*), intent(in) :: fname, argname
        integer, intent(out), optional :: stat
        character(len=*), intent(inout), optional :: errmsg
        character(len=32) :: b1, b2
        len_ok = n == expect
        if (.not. len_ok) then
            write (b1, '(i0)') n
            write (b2, '(i0)') expect
            call finish(GRAN_ERR_INVALID, fname, argname//' has '//trim(b1)// &
                ' elements; expected '//trim(b2), stat, errmsg)
        end if
    end function len_ok

    ! ---- lifecycle, errors, version ------------------------------------------------

    !> Create an empty system into sys (an existing system in sys is NOT destroyed).
    subroutine gran_create(sys, stat, errmsg)
        type(gran_system_t), intent(out) :: sys
        integer, intent(out), optional :: stat
        character(len=*), intent(inout), optional :: errmsg
        integer(c_int) :: st
        st = c_gran_create(sys%ptr)
        if (st /= GRAN_OK) sys%ptr = c_null_ptr
        call check(sys, st, 'gran_create', stat, errmsg)
    end subroutine gran_create

    !> Destroy the system and null the handle; a no-op on a null handle.
    subroutine gran_destroy(sys)
        type(gran_system_t), intent(inout) :: sys
        if (c_associated(sys%ptr)) call c_gran_destroy(sys%ptr)
        sys%ptr = c_null_ptr
    end subroutine gran_destroy

    !> Whether sys holds a live system.
    logical function gran_associated(sys)
        type(gran_system_t), intent(in) :: sys
        gran_associated = c_associated(sys%ptr)
    end function gran_associated

    !> Message of the last failed C call on sys ('' after success).
    function gran_last_error(sys) result(msg)
        type(gran_system_t), intent(in) :: sys
        character(len=:), allocatable :: msg
        msg = c2f(c_gran_last_error(sys%ptr))
    end function gran_last_error

    function gran_status_string(status) result(s)
        integer, intent(in) :: status
        character(len=:), allocatable :: s
        s = c2f(c_gran_status_string(int(status, c_int)))
    end function gran_status_string

    !> "MAJOR.MINOR.PATCH" of the linked library.
    function gran_version_string() result(s)
        character(len=:), allocatable :: s
        s = c2f(c_gran_version_string())
    end function gran_version_string

    integer function gran_version_number()
        gran_version_number = int(c_gran_version_number())
    end function gran_version_number

    ! ---- configuration -------------------------------------------------------------

    !> lo(3), hi(3), periodic(3) logical.
    subroutine gran_set_box(sys, lo, hi, periodic, stat, errmsg)
        type(gran_system_t), intent(inout) :: sys
        real(c_double), intent(in) :: lo(:), hi(:)
        logical, intent(in) :: periodic(:)
        integer, intent(out), optional :: stat
        character(len=*), intent(inout), optional :: errmsg
        integer(c_int) :: p(3)
        real(c_double) :: l(3), h(3)
        if (.not. len_ok(size(lo), 3, 'gran_set_box', 'lo', stat, errmsg)) return
        if (.not. len_ok(size(hi), 3, 'gran_set_box', 'hi', stat, errmsg)) return
        if (.not. len_ok(size(periodic), 3, 'gran_set_box', 'periodic', stat, errmsg)) return
        l = lo
        h = hi
        p = merge(1_c_int, 0_c_int, periodic)
        call check(sys, c_gran_set_box(sys%ptr, l, h, p), 'gran_set_box', stat, errmsg)
    end subroutine gran_set_box

    subroutine gran_set_timestep(sys, dt, stat, errmsg)
        type(gran_system_t), intent(inout) :: sys
        real(c_double), intent(in) :: dt
        integer, intent(out), optional :: stat
        character(len=*), intent(inout), optional :: errmsg
        call check(sys, c_gran_set_timestep(sys%ptr, dt), 'gran_set_timestep', stat, errmsg)
    end subroutine gran_set_timestep

    !> g(3).
    subroutine gran_set_gravity(sys, g, stat, errmsg)
        type(gran_system_t), intent(inout) :: sys
        real(c_double), intent(in) :: g(:)
        integer, intent(out), optional :: stat
        character(len=*), intent(inout), optional :: errmsg
        real(c_double) :: g3(3)
        if (.not. len_ok(size(g), 3, 'gran_set_gravity', 'g', stat, errmsg)) return
        g3 = g
        call check(sys, c_gran_set_gravity(sys%ptr, g3), 'gran_set_gravity', stat, errmsg)
    end subroutine gran_set_gravity

    subroutine gran_set_skin(sys, skin, stat, errmsg)
        type(gran_system_t), intent(inout) :: sys
        real(c_double), intent(in) :: skin
        integer, intent(out), optional :: stat
        character(len=*), intent(inout), optional :: errmsg
        call check(sys, c_gran_set_skin(sys%ptr, skin), 'gran_set_skin', stat, errmsg)
    end subroutine gran_set_skin

    subroutine set_pair_style_id(sys, model, kn, gamma_n, xmu, dampflag, stat, errmsg)
        type(gran_system_t), intent(inout) :: sys
        integer, intent(in) :: model, dampflag
        real(c_double), intent(in) :: kn, gamma_n, xmu
        integer, intent(out), optional :: stat
        character(len=*), intent(inout), optional :: errmsg
        call check(sys, c_gran_set_pair_style(sys%ptr, int(model, c_int), kn, gamma_n, xmu, &
            int(dampflag, c_int)), 'gran_set_pair_style', stat, errmsg)
    end subroutine set_pair_style_id

    !> As gran_set_pair_style, with the model given by its LAMMPS name.
    subroutine gran_set_pair_style_name(sys, name, kn, gamma_n, xmu, dampflag, stat, errmsg)
        type(gran_system_t), intent(inout) :: sys
        character(len=*), intent(in) :: name
        integer, intent(in) :: dampflag
        real(c_double), intent(in) :: kn, gamma_n, xmu
        integer, intent(out), optional :: stat
        character(len=*), intent(inout), optional :: errmsg
        integer :: model, st
        call gran_model_from_name(name, model, st)
        if (st /= GRAN_OK) then
            call finish(int(st, c_int), 'gran_set_pair_style_name', 'unknown pair style "'// &
                trim(name)//'"; use e.g. gran/hooke, gran/hooke/history, gran/hertz/history', &
                stat, errmsg)
            return
        end if
        call set_pair_style_id(sys, model, kn, gamma_n, xmu, dampflag, stat, errmsg)
    end subroutine gran_set_pair_style_name

    subroutine gran_set_tangential(sys, kt, gamma_t, stat, errmsg)
        type(gran_system_t), intent(inout) :: sys
        real(c_double), intent(in) :: kt, gamma_t
        integer, intent(out), optional :: stat
        character(len=*), intent(inout), optional :: errmsg
        call check(sys, c_gran_set_tangential(sys%ptr, kt, gamma_t), 'gran_set_tangential', &
            stat, errmsg)
    end subroutine gran_set_tangential

    subroutine gran_set_limit_damping(sys, on, stat, errmsg)
        type(gran_system_t), intent(inout) :: sys
        logical, intent(in) :: on
        integer, intent(out), optional :: stat
        character(len=*), intent(inout), optional :: errmsg
        call check(sys, c_gran_set_limit_damping(sys%ptr, merge(1_c_int, 0_c_int, on)), &
            'gran_set_limit_damping', stat, errmsg)
    end subroutine gran_set_limit_damping

    !> Model constant from a LAMMPS style name (trailing blanks ignored).
    subroutine gran_model_from_name(name, model, stat, errmsg)
        character(len=*), intent(in) :: name
        integer, intent(out) :: model
        integer, intent(out), optional :: stat
        character(len=*), intent(inout), optional :: errmsg
        integer(c_int) :: m, st
        m = -1
        st = c_gran_model_from_name(trim(name)//c_null_char, m)
        model = int(m)
        if (st /= GRAN_OK) then
            call finish(st, 'gran_model_from_name', 'unknown model name "'//trim(name)// &
                '"; accepted: hooke, hooke/history, hertz/history, no_history, history,'// &
                ' hertzian, each with or without gran/', stat, errmsg)
        else
            call finish(st, 'gran_model_from_name', '', stat, errmsg)
        end if
    end subroutine gran_model_from_name

    function gran_model_name(model) result(s)
        integer, intent(in) :: model
        character(len=:), allocatable :: s
        s = c2f(c_gran_model_name(int(model, c_int)))
    end function gran_model_name

    subroutine gran_set_threads(sys, nthreads, stat, errmsg)
        type(gran_system_t), intent(inout) :: sys
        integer, intent(in) :: nthreads
        integer, intent(out), optional :: stat
        character(len=*), intent(inout), optional :: errmsg
        call check(sys, c_gran_set_threads(sys%ptr, int(nthreads, c_int)), 'gran_set_threads', &
            stat, errmsg)
    end subroutine gran_set_threads

    ! ---- particles -----------------------------------------------------------------

    !> Add n = size(x,2) spheres: x(3,n), radius(n), density(n); optional v(3,n),
    !> omega(3,n) (zero when absent) and ids(n) receiving the new ids. All-or-nothing.
    subroutine gran_add_particles(sys, x, radius, density, v, omega, ids, stat, errmsg)
        type(gran_system_t), intent(inout) :: sys
        real(c_double), intent(in), target, contiguous :: x(:, :), radius(:), density(:)
        real(c_double), intent(in), target, contiguous, optional :: v(:, :), omega(:, :)
        integer(c_int64_t), intent(out), target, contiguous, optional :: ids(:)
        integer, intent(out), optional :: stat
        character(len=*), intent(inout), optional :: errmsg
        character(len=*), parameter :: fn = 'gran_add_particles'
        type(c_ptr) :: pv, pw, pid
        integer :: n
        n = size(x, 2)
        if (.not. shape_ok(size(x, 1), n, -1, fn, 'x', stat, errmsg)) return
        if (.not. shape_ok(3, size(radius), n, fn, 'radius', stat, errmsg)) return
        if (.not. shape_ok(3, size(density), n, fn, 'density', stat, errmsg)) return
        pv = c_null_ptr
        pw = c_null_ptr
        pid = c_null_ptr
        if (present(v)) then
            if (.not. shape_ok(size(v, 1), size(v, 2), n, fn, 'v', stat, errmsg)) return
            if (n > 0) pv = c_loc(v)
        end if
        if (present(omega)) then
            if (.not. shape_ok(size(omega, 1), size(omega, 2), n, fn, 'omega', stat, errmsg)) return
            if (n > 0) pw = c_loc(omega)
        end if
        if (present(ids)) then
            if (.not. shape_ok(3, size(ids), n, fn, 'ids', stat, errmsg)) return
            if (n > 0) pid = c_loc(ids)
        end if
        if (n == 0) then
            ! nothing to add; still let the library check the handle and state
            call check(sys, c_gran_add_particles(sys%ptr, 0_c_size_t, c_null_ptr, c_null_ptr, &
                c_null_ptr, c_null_ptr, c_null_ptr, c_null_ptr), fn, stat, errmsg)
            return
        end if
        call check(sys, c_gran_add_particles(sys%ptr, int(n, c_size_t), c_loc(x), pv, pw, &
            c_loc(radius), c_loc(density), pid), fn, stat, errmsg)
    end subroutine gran_add_particles

    subroutine gran_set_frozen(sys, id, frozen, stat, errmsg)
        type(gran_system_t), intent(inout) :: sys
        integer(c_int64_t), intent(in) :: id
        logical, intent(in) :: frozen
        integer, intent(out), optional :: stat
        character(len=*), intent(inout), optional :: errmsg
        call check(sys, c_gran_set_frozen(sys%ptr, id, merge(1_c_int, 0_c_int, frozen)), &
            'gran_set_frozen', stat, errmsg)
    end subroutine gran_set_frozen

    subroutine gran_get_frozen(sys, id, frozen, stat, errmsg)
        type(gran_system_t), intent(in) :: sys
        integer(c_int64_t), intent(in) :: id
        logical, intent(out) :: frozen
        integer, intent(out), optional :: stat
        character(len=*), intent(inout), optional :: errmsg
        integer(c_int) :: f
        f = 0
        call check(sys, c_gran_get_frozen(sys%ptr, id, f), 'gran_get_frozen', stat, errmsg)
        frozen = f /= 0
    end subroutine gran_get_frozen

    !> Number of particles (0 for a null handle).
    function gran_count(sys) result(n)
        type(gran_system_t), intent(in) :: sys
        integer(c_int64_t) :: n
        n = int(c_gran_count(sys%ptr), c_int64_t)
    end function gran_count

    !> x(3, gran_count(sys)), unwrapped positions allowed on periodic axes.
    subroutine gran_set_positions(sys, x, stat, errmsg)
        type(gran_system_t), intent(inout) :: sys
        real(c_double), intent(in), target, contiguous :: x(:, :)
        integer, intent(out), optional :: stat
        character(len=*), intent(inout), optional :: errmsg
        real(c_double), target :: dummy(3)
        if (.not. shape_ok(size(x, 1), 0, -1, 'gran_set_positions', 'x', stat, errmsg)) return
        if (size(x) == 0) then
            call check(sys, c_gran_set_positions(sys%ptr, c_loc(dummy), 0_c_size_t), &
                'gran_set_positions', stat, errmsg)
        else
            call check(sys, c_gran_set_positions(sys%ptr, c_loc(x), int(size(x, 2), c_size_t)), &
                'gran_set_positions', stat, errmsg)
        end if
    end subroutine gran_set_positions

    subroutine gran_set_velocities(sys, v, stat, errmsg)
        type(gran_system_t), intent(inout) :: sys
        real(c_double), intent(in), target, contiguous :: v(:, :)
        integer, intent(out), optional :: stat
        character(len=*), intent(inout), optional :: errmsg
        real(c_double), target :: dummy(3)
        if (.not. shape_ok(size(v, 1), 0, -1, 'gran_set_velocities', 'v', stat, errmsg)) return
        if (size(v) == 0) then
            call check(sys, c_gran_set_velocities(sys%ptr, c_loc(dummy), 0_c_size_t), &
                'gran_set_velocities', stat, errmsg)
        else
            call check(sys, c_gran_set_velocities(sys%ptr, c_loc(v), int(size(v, 2), c_size_t)), &
                'gran_set_velocities', stat, errmsg)
        end if
    end subroutine gran_set_velocities

    subroutine gran_set_omegas(sys, omega, stat, errmsg)
        type(gran_system_t), intent(inout) :: sys
        real(c_double), intent(in), target, contiguous :: omega(:, :)
        integer, intent(out), optional :: stat
        character(len=*), intent(inout), optional :: errmsg
        real(c_double), target :: dummy(3)
        if (.not. shape_ok(size(omega, 1), 0, -1, 'gran_set_omegas', 'omega', stat, errmsg)) return
        if (size(omega) == 0) then
            call check(sys, c_gran_set_omegas(sys%ptr, c_loc(dummy), 0_c_size_t), &
                'gran_set_omegas', stat, errmsg)
        else
            call check(sys, c_gran_set_omegas(sys%ptr, c_loc(omega), &
                int(size(omega, 2), c_size_t)), 'gran_set_omegas', stat, errmsg)
        end if
    end subroutine gran_set_omegas

    ! ---- running -------------------------------------------------------------------

    subroutine step_i64(sys, nsteps, stat, errmsg)
        type(gran_system_t), intent(inout) :: sys
        integer(c_int64_t), intent(in) :: nsteps
        integer, intent(out), optional :: stat
        character(len=*), intent(inout), optional :: errmsg
        call check(sys, c_gran_step(sys%ptr, nsteps), 'gran_step', stat, errmsg)
    end subroutine step_i64

    subroutine step_i32(sys, nsteps, stat, errmsg)
        type(gran_system_t), intent(inout) :: sys
        integer(c_int32_t), intent(in) :: nsteps
        integer, intent(out), optional :: stat
        character(len=*), intent(inout), optional :: errmsg
        call check(sys, c_gran_step(sys%ptr, int(nsteps, c_int64_t)), 'gran_step', stat, errmsg)
    end subroutine step_i32

    function gran_current_step(sys) result(n)
        type(gran_system_t), intent(in) :: sys
        integer(c_int64_t) :: n
        n = c_gran_current_step(sys%ptr)
    end function gran_current_step

    function gran_current_time(sys) result(t)
        type(gran_system_t), intent(in) :: sys
        real(c_double) :: t
        t = c_gran_current_time(sys%ptr)
    end function gran_current_time

    ! ---- reading state -------------------------------------------------------------

    subroutine gran_get_ids(sys, ids, stat, errmsg)
        type(gran_system_t), intent(in) :: sys
        integer(c_int64_t), intent(out), target, contiguous :: ids(:)
        integer, intent(out), optional :: stat
        character(len=*), intent(inout), optional :: errmsg
        integer(c_int64_t), target :: dummy(1)
        if (size(ids) == 0) then
            call check(sys, c_gran_get_ids(sys%ptr, c_loc(dummy), 0_c_size_t), 'gran_get_ids', &
                stat, errmsg)
        else
            call check(sys, c_gran_get_ids(sys%ptr, c_loc(ids), int(size(ids), c_size_t)), &
                'gran_get_ids', stat, errmsg)
        end if
    end subroutine gran_get_ids

    subroutine gran_get_images(sys, image, stat, errmsg)
        type(gran_system_t), intent(in) :: sys
        integer(c_int32_t), intent(out), target, contiguous :: image(:, :)
        integer, intent(out), optional :: stat
        character(len=*), intent(inout), optional :: errmsg
        integer(c_int32_t), target :: dummy(3)
        if (.not. shape_ok(size(image, 1), 0, -1, 'gran_get_images', 'image', stat, errmsg)) return
        if (size(image) == 0) then
            call check(sys, c_gran_get_images(sys%ptr, c_loc(dummy), 0_c_size_t), &
                'gran_get_images', stat, errmsg)
        else
            call check(sys, c_gran_get_images(sys%ptr, c_loc(image), &
                int(size(image, 2), c_size_t)), 'gran_get_images', stat, errmsg)
        end if
    end subroutine gran_get_images

    !> Shared body of the (3,n) double getters; which selects the C function.
    subroutine get_vec(sys, which, fn, arg, a, stat, errmsg)
        type(gran_system_t), intent(in) :: sys
        integer, intent(in) :: which
        character(len=*), intent(in) :: fn, arg
        real(c_double), intent(inout), target, contiguous :: a(:, :)
        integer, intent(out), optional :: stat
        character(len=*), intent(inout), optional :: errmsg
        real(c_double), target :: dummy(3)
        type(c_ptr) :: p
        integer(c_size_t) :: n
        integer(c_int) :: st
        if (.not. shape_ok(size(a, 1), 0, -1, fn, arg, stat, errmsg)) return
        if (size(a) == 0) then
            p = c_loc(dummy)
            n = 0
        else
            p = c_loc(a)
            n = int(size(a, 2), c_size_t)
        end if
        select case (which)
        case (1)
            st = c_gran_get_positions(sys%ptr, p, n)
        case (2)
            st = c_gran_get_velocities(sys%ptr, p, n)
        case (3)
            st = c_gran_get_omegas(sys%ptr, p, n)
        case (4)
            st = c_gran_get_forces(sys%ptr, p, n)
        case default
            st = c_gran_get_torques(sys%ptr, p, n)
        end select
        call check(sys, st, fn, stat, errmsg)
    end subroutine get_vec

    !> Shared body of the (n) double getters.
    subroutine get_scalar(sys, which, fn, a, stat, errmsg)
        type(gran_system_t), intent(in) :: sys
        integer, intent(in) :: which
        character(len=*), intent(in) :: fn
        real(c_double), intent(inout), target, contiguous :: a(:)
        integer, intent(out), optional :: stat
        character(len=*), intent(inout), optional :: errmsg
        real(c_double), target :: dummy(1)
        type(c_ptr) :: p
        integer(c_size_t) :: n
        integer(c_int) :: st
        if (size(a) == 0) then
            p = c_loc(dummy)
            n = 0
        else
            p = c_loc(a)
            n = int(size(a), c_size_t)
        end if
        if (which == 1) then
            st = c_gran_get_radii(sys%ptr, p, n)
        else
            st = c_gran_get_masses(sys%ptr, p, n)
        end if
        call check(sys, st, fn, stat, errmsg)
    end subroutine get_scalar

    !> x(3, >= gran_count(sys)), wrapped into the box on periodic axes.
    subroutine gran_get_positions(sys, x, stat, errmsg)
        type(gran_system_t), intent(in) :: sys
        real(c_double), intent(inout), contiguous :: x(:, :)
        integer, intent(out), optional :: stat
        character(len=*), intent(inout), optional :: errmsg
        call get_vec(sys, 1, 'gran_get_positions', 'x', x, stat, errmsg)
    end subroutine gran_get_positions

    subroutine gran_get_velocities(sys, v, stat, errmsg)
        type(gran_system_t), intent(in) :: sys
        real(c_double), intent(inout), contiguous :: v(:, :)
        integer, intent(out), optional :: stat
        character(len=*), intent(inout), optional :: errmsg
        call get_vec(sys, 2, 'gran_get_velocities', 'v', v, stat, errmsg)
    end subroutine gran_get_velocities

    subroutine gran_get_omegas(sys, omega, stat, errmsg)
        type(gran_system_t), intent(in) :: sys
        real(c_double), intent(inout), contiguous :: omega(:, :)
        integer, intent(out), optional :: stat
        character(len=*), intent(inout), optional :: errmsg
        call get_vec(sys, 3, 'gran_get_omegas', 'omega', omega, stat, errmsg)
    end subroutine gran_get_omegas

    subroutine gran_get_forces(sys, f, stat, errmsg)
        type(gran_system_t), intent(in) :: sys
        real(c_double), intent(inout), contiguous :: f(:, :)
        integer, intent(out), optional :: stat
        character(len=*), intent(inout), optional :: errmsg
        call get_vec(sys, 4, 'gran_get_forces', 'f', f, stat, errmsg)
    end subroutine gran_get_forces

    subroutine gran_get_torques(sys, t, stat, errmsg)
        type(gran_system_t), intent(in) :: sys
        real(c_double), intent(inout), contiguous :: t(:, :)
        integer, intent(out), optional :: stat
        character(len=*), intent(inout), optional :: errmsg
        call get_vec(sys, 5, 'gran_get_torques', 't', t, stat, errmsg)
    end subroutine gran_get_torques

    subroutine gran_get_radii(sys, r, stat, errmsg)
        type(gran_system_t), intent(in) :: sys
        real(c_double), intent(inout), contiguous :: r(:)
        integer, intent(out), optional :: stat
        character(len=*), intent(inout), optional :: errmsg
        call get_scalar(sys, 1, 'gran_get_radii', r, stat, errmsg)
    end subroutine gran_get_radii

    subroutine gran_get_masses(sys, m, stat, errmsg)
        type(gran_system_t), intent(in) :: sys
        real(c_double), intent(inout), contiguous :: m(:)
        integer, intent(out), optional :: stat
        character(len=*), intent(inout), optional :: errmsg
        call get_scalar(sys, 2, 'gran_get_masses', m, stat, errmsg)
    end subroutine gran_get_masses

    subroutine gran_get_energy(sys, ke_translational, ke_rotational, stat, errmsg)
        type(gran_system_t), intent(in) :: sys
        real(c_double), intent(out) :: ke_translational, ke_rotational
        integer, intent(out), optional :: stat
        character(len=*), intent(inout), optional :: errmsg
        ke_translational = 0
        ke_rotational = 0
        call check(sys, c_gran_get_energy(sys%ptr, ke_translational, ke_rotational), &
            'gran_get_energy', stat, errmsg)
    end subroutine gran_get_energy

    function gran_contact_count(sys) result(n)
        type(gran_system_t), intent(in) :: sys
        integer(c_int64_t) :: n
        n = int(c_gran_contact_count(sys%ptr), c_int64_t)
    end function gran_contact_count

    function gran_neighbor_count(sys) result(n)
        type(gran_system_t), intent(in) :: sys
        integer(c_int64_t) :: n
        n = int(c_gran_neighbor_count(sys%ptr), c_int64_t)
    end function gran_neighbor_count

    subroutine gran_get_profile(sys, p, stat, errmsg)
        type(gran_system_t), intent(in) :: sys
        type(gran_profile_t), intent(out) :: p
        integer, intent(out), optional :: stat
        character(len=*), intent(inout), optional :: errmsg
        p = gran_profile_t(0, 0, 0, 0, 0, 0)
        call check(sys, c_gran_get_profile(sys%ptr, p), 'gran_get_profile', stat, errmsg)
    end subroutine gran_get_profile

    subroutine gran_reset_profile(sys, stat, errmsg)
        type(gran_system_t), intent(in) :: sys
        integer, intent(out), optional :: stat
        character(len=*), intent(inout), optional :: errmsg
        call check(sys, c_gran_reset_profile(sys%ptr), 'gran_reset_profile', stat, errmsg)
    end subroutine gran_reset_profile

    ! ---- input and output ----------------------------------------------------------
    ! LAMMPS data files in, LAMMPS dumps and VTK files out; files are written atomically
    ! (a temporary file next to the target, renamed over it).

    !> Add the particles of a LAMMPS data file of atom style sphere (or granular),
    !> all-or-nothing; added (optional) gets their number. Each keeps its LAMMPS id and
    !> type. Without a box the header's bounds become it, no axis periodic; with one they
    !> must equal it. Malformed content gives GRAN_ERR_FORMAT with the line number.
    subroutine gran_read_lammps_data(sys, path, added, stat, errmsg)
        type(gran_system_t), intent(inout) :: sys
        character(len=*), intent(in) :: path
        integer, intent(out), optional :: added
        integer, intent(out), optional :: stat
        character(len=*), intent(inout), optional :: errmsg
        integer(c_size_t) :: k
        k = 0
        call check(sys, c_gran_read_lammps_data(sys%ptr, trim(path)//c_null_char, k), &
            'gran_read_lammps_data', stat, errmsg)
        if (present(added)) added = int(k)
    end subroutine gran_read_lammps_data

    !> id receives the libgran id of the particle with LAMMPS id lammps_id (-1 if none,
    !> GRAN_ERR_RANGE). Takes time proportional to the number of particles; for many, read
    !> gran_get_lammps_ids once.
    subroutine gran_find_lammps_id(sys, lammps_id, id, stat, errmsg)
        type(gran_system_t), intent(in) :: sys
        integer(c_int64_t), intent(in) :: lammps_id
        integer(c_int64_t), intent(out) :: id
        integer, intent(out), optional :: stat
        character(len=*), intent(inout), optional :: errmsg
        id = -1
        call check(sys, c_gran_find_lammps_id(sys%ptr, lammps_id, id), 'gran_find_lammps_id', &
            stat, errmsg)
    end subroutine gran_find_lammps_id

    !> ids(>= gran_count(sys)): every particle's LAMMPS id in id order, -1 for particles
    !> that did not come from a data file.
    subroutine gran_get_lammps_ids(sys, ids, stat, errmsg)
        type(gran_system_t), intent(in) :: sys
        integer(c_int64_t), intent(inout), target, contiguous :: ids(:)
        integer, intent(out), optional :: stat
        character(len=*), intent(inout), optional :: errmsg
        integer(c_int64_t), target :: dummy(1)
        if (size(ids) == 0) then
            call check(sys, c_gran_get_lammps_ids(sys%ptr, c_loc(dummy), 0_c_size_t), &
                'gran_get_lammps_ids', stat, errmsg)
        else
            call check(sys, c_gran_get_lammps_ids(sys%ptr, c_loc(ids), &
                int(size(ids), c_size_t)), 'gran_get_lammps_ids', stat, errmsg)
        end if
    end subroutine gran_get_lammps_ids

    !> Write the current state as one frame of a LAMMPS text dump (style custom: id type
    !> radius x y z vx vy vz omegax omegay omegaz fx fy fz), replacing the file or, with
    !> append = .true., after its frames. The id is the LAMMPS id of a particle from a data
    !> file, else the libgran id + 1.
    subroutine gran_write_lammps_dump(sys, path, append, stat, errmsg)
        type(gran_system_t), intent(in) :: sys
        character(len=*), intent(in) :: path
        logical, intent(in), optional :: append
        integer, intent(out), optional :: stat
        character(len=*), intent(inout), optional :: errmsg
        integer(c_int) :: a
        a = 0
        if (present(append)) a = merge(1_c_int, 0_c_int, append)
        call check(sys, c_gran_write_lammps_dump(sys%ptr, trim(path)//c_null_char, a), &
            'gran_write_lammps_dump', stat, errmsg)
    end subroutine gran_write_lammps_dump

    !> Write the particles as VTK XML PolyData (.vtp, ASCII) with point data id, type,
    !> radius, velocity, angular_velocity and force.
    subroutine gran_write_vtk(sys, path, stat, errmsg)
        type(gran_system_t), intent(in) :: sys
        character(len=*), intent(in) :: path
        integer, intent(out), optional :: stat
        character(len=*), intent(inout), optional :: errmsg
        call check(sys, c_gran_write_vtk(sys%ptr, trim(path)//c_null_char), 'gran_write_vtk', &
            stat, errmsg)
    end subroutine gran_write_vtk

    !> Write the walls, where they are now, as VTK XML PolyData (.vtp, ASCII) clipped to
    !> the region [lo(3), hi(3)], hi > lo; cell data wall is the wall id.
    subroutine gran_write_vtk_walls(sys, path, lo, hi, stat, errmsg)
        type(gran_system_t), intent(in) :: sys
        character(len=*), intent(in) :: path
        real(c_double), intent(in) :: lo(:), hi(:)
        integer, intent(out), optional :: stat
        character(len=*), intent(inout), optional :: errmsg
        character(len=*), parameter :: fn = 'gran_write_vtk_walls'
        real(c_double) :: l(3), h(3)
        if (.not. len_ok(size(lo), 3, fn, 'lo', stat, errmsg)) return
        if (.not. len_ok(size(hi), 3, fn, 'hi', stat, errmsg)) return
        l = lo
        h = hi
        call check(sys, c_gran_write_vtk_walls(sys%ptr, trim(path)//c_null_char, l, h), fn, &
            stat, errmsg)
    end subroutine gran_write_vtk_walls

    ! ---- checkpoints ---------------------------------------------------------------
    ! Everything that affects the future is saved but the callbacks: install them again
    ! after loading. Paths ignore trailing blanks.

    !> Save a checkpoint to path, atomically (a temporary file next to it, renamed over it).
    subroutine gran_save(sys, path, stat, errmsg)
        type(gran_system_t), intent(in) :: sys
        character(len=*), intent(in) :: path
        integer, intent(out), optional :: stat
        character(len=*), intent(inout), optional :: errmsg
        call check(sys, c_gran_save(sys%ptr, trim(path)//c_null_char), 'gran_save', stat, errmsg)
    end subroutine gran_save

    !> Load a checkpoint file into sys, a new system (an existing system in sys is NOT
    !> destroyed). On failure sys is null.
    subroutine gran_load(sys, path, stat, errmsg)
        type(gran_system_t), intent(out) :: sys
        character(len=*), intent(in) :: path
        integer, intent(out), optional :: stat
        character(len=*), intent(inout), optional :: errmsg
        integer(c_int) :: st
        st = c_gran_load(trim(path)//c_null_char, sys%ptr)
        call check_loaded(sys, st, 'gran_load', stat, errmsg)
    end subroutine gran_load

    !> The checkpoint gran_save would write, into buffer, allocated to its size in bytes.
    subroutine gran_save_buffer(sys, buffer, stat, errmsg)
        type(gran_system_t), intent(in) :: sys
        integer(c_int8_t), allocatable, target, intent(out) :: buffer(:)
        integer, intent(out), optional :: stat
        character(len=*), intent(inout), optional :: errmsg
        integer(c_size_t) :: n, filled
        integer(c_int) :: st
        st = c_gran_save_buffer(sys%ptr, c_null_ptr, 0_c_size_t, n)
        if (st == GRAN_OK) then
            allocate (buffer(n))
            st = c_gran_save_buffer(sys%ptr, c_loc(buffer), n, filled)
        else
            allocate (buffer(0))
        end if
        call check(sys, st, 'gran_save_buffer', stat, errmsg)
    end subroutine gran_save_buffer

    !> Load a checkpoint from the bytes of gran_save_buffer into sys, as gran_load.
    subroutine gran_load_buffer(sys, buffer, stat, errmsg)
        type(gran_system_t), intent(out) :: sys
        integer(c_int8_t), intent(in) :: buffer(:)
        integer, intent(out), optional :: stat
        character(len=*), intent(inout), optional :: errmsg
        integer(c_int) :: st
        st = c_gran_load_buffer(buffer, int(size(buffer), c_size_t), sys%ptr)
        call check_loaded(sys, st, 'gran_load_buffer', stat, errmsg)
    end subroutine gran_load_buffer

    !> After a failed load the library returns an empty system holding the message (or
    !> none, out of memory): report it, destroy it, leave sys null.
    subroutine check_loaded(sys, st, fname, stat, errmsg)
        type(gran_system_t), intent(inout) :: sys
        integer(c_int), intent(in) :: st
        character(len=*), intent(in) :: fname
        integer, intent(out), optional :: stat
        character(len=*), intent(inout), optional :: errmsg
        character(len=:), allocatable :: msg
        if (st == GRAN_OK) then
            call finish(st, fname, '', stat, errmsg)
        else if (.not. c_associated(sys%ptr)) then
            call finish(st, fname, gran_status_string(int(st)), stat, errmsg)
        else
            msg = gran_last_error(sys)
            call gran_destroy(sys)
            call finish(st, fname, msg, stat, errmsg)
        end if
    end subroutine check_loaded

    ! ---- walls ---------------------------------------------------------------------
    ! Axes are numbered as in C, 0 (x), 1 (y), 2 (z); wall ids count up from 0.

    !> A plane normal to axis at coordinate position; particles on its high side for
    !> side = +1 (a floor), on its low side for -1 (a ceiling). wall_id receives its id.
    subroutine gran_add_wall_plane(sys, axis, position, side, wall_id, stat, errmsg)
        type(gran_system_t), intent(inout) :: sys
        integer, intent(in) :: axis, side
        real(c_double), intent(in) :: position
        integer, intent(out), optional :: wall_id
        integer, intent(out), optional :: stat
        character(len=*), intent(inout), optional :: errmsg
        integer(c_int) :: w
        w = -1
        call check(sys, c_gran_add_wall_plane(sys%ptr, int(axis, c_int), position, &
            int(side, c_int), w), 'gran_add_wall_plane', stat, errmsg)
        if (present(wall_id)) wall_id = int(w)
    end subroutine gran_add_wall_plane

    !> A cylinder along axis with the particles inside; (c1, c2) is its center in the other
    !> two coordinates in cyclic order: (y, z) for axis 0, (z, x) for 1, (x, y) for 2.
    subroutine gran_add_wall_cylinder(sys, axis, c1, c2, radius, wall_id, stat, errmsg)
        type(gran_system_t), intent(inout) :: sys
        integer, intent(in) :: axis
        real(c_double), intent(in) :: c1, c2, radius
        integer, intent(out), optional :: wall_id
        integer, intent(out), optional :: stat
        character(len=*), intent(inout), optional :: errmsg
        integer(c_int) :: w
        w = -1
        call check(sys, c_gran_add_wall_cylinder(sys%ptr, int(axis, c_int), c1, c2, radius, w), &
            'gran_add_wall_cylinder', stat, errmsg)
        if (present(wall_id)) wall_id = int(w)
    end subroutine gran_add_wall_cylinder

    !> Number of walls (0 for a null handle).
    function gran_wall_count(sys) result(n)
        type(gran_system_t), intent(in) :: sys
        integer(c_int64_t) :: n
        n = int(c_gran_wall_count(sys%ptr), c_int64_t)
    end function gran_wall_count

    subroutine set_wall_pair_style_id(sys, wall_id, model, kn, gamma_n, xmu, dampflag, stat, &
            errmsg)
        type(gran_system_t), intent(inout) :: sys
        integer, intent(in) :: wall_id, model, dampflag
        real(c_double), intent(in) :: kn, gamma_n, xmu
        integer, intent(out), optional :: stat
        character(len=*), intent(inout), optional :: errmsg
        call check(sys, c_gran_set_wall_pair_style(sys%ptr, int(wall_id, c_int), &
            int(model, c_int), kn, gamma_n, xmu, int(dampflag, c_int)), &
            'gran_set_wall_pair_style', stat, errmsg)
    end subroutine set_wall_pair_style_id

    !> As gran_set_wall_pair_style, with the model given by its LAMMPS name.
    subroutine gran_set_wall_pair_style_name(sys, wall_id, name, kn, gamma_n, xmu, dampflag, &
            stat, errmsg)
        type(gran_system_t), intent(inout) :: sys
        integer, intent(in) :: wall_id, dampflag
        character(len=*), intent(in) :: name
        real(c_double), intent(in) :: kn, gamma_n, xmu
        integer, intent(out), optional :: stat
        character(len=*), intent(inout), optional :: errmsg
        integer :: model, st
        call gran_model_from_name(name, model, st)
        if (st /= GRAN_OK) then
            call finish(int(st, c_int), 'gran_set_wall_pair_style_name', 'unknown pair style "'// &
                trim(name)//'"; use e.g. gran/hooke, gran/hooke/history, gran/hertz/history', &
                stat, errmsg)
            return
        end if
        call set_wall_pair_style_id(sys, wall_id, model, kn, gamma_n, xmu, dampflag, stat, errmsg)
    end subroutine gran_set_wall_pair_style_name

    subroutine gran_set_wall_tangential(sys, wall_id, kt, gamma_t, stat, errmsg)
        type(gran_system_t), intent(inout) :: sys
        integer, intent(in) :: wall_id
        real(c_double), intent(in) :: kt, gamma_t
        integer, intent(out), optional :: stat
        character(len=*), intent(inout), optional :: errmsg
        call check(sys, c_gran_set_wall_tangential(sys%ptr, int(wall_id, c_int), kt, gamma_t), &
            'gran_set_wall_tangential', stat, errmsg)
    end subroutine gran_set_wall_tangential

    !> Displacement A - A cos(2 pi t / period) along axis, t counted from this call.
    subroutine gran_set_wall_wiggle(sys, wall_id, axis, amplitude, period, stat, errmsg)
        type(gran_system_t), intent(inout) :: sys
        integer, intent(in) :: wall_id, axis
        real(c_double), intent(in) :: amplitude, period
        integer, intent(out), optional :: stat
        character(len=*), intent(inout), optional :: errmsg
        call check(sys, c_gran_set_wall_wiggle(sys%ptr, int(wall_id, c_int), int(axis, c_int), &
            amplitude, period), 'gran_set_wall_wiggle', stat, errmsg)
    end subroutine gran_set_wall_wiggle

    subroutine gran_set_wall_shear(sys, wall_id, axis, velocity, stat, errmsg)
        type(gran_system_t), intent(inout) :: sys
        integer, intent(in) :: wall_id, axis
        real(c_double), intent(in) :: velocity
        integer, intent(out), optional :: stat
        character(len=*), intent(inout), optional :: errmsg
        call check(sys, c_gran_set_wall_shear(sys%ptr, int(wall_id, c_int), int(axis, c_int), &
            velocity), 'gran_set_wall_shear', stat, errmsg)
    end subroutine gran_set_wall_shear

    !> f(3): the force the particles exerted on the wall at the last force evaluation.
    subroutine gran_get_wall_force(sys, wall_id, f, stat, errmsg)
        type(gran_system_t), intent(in) :: sys
        integer, intent(in) :: wall_id
        real(c_double), intent(inout) :: f(:)
        integer, intent(out), optional :: stat
        character(len=*), intent(inout), optional :: errmsg
        real(c_double) :: f3(3)
        integer(c_int) :: st
        if (.not. len_ok(size(f), 3, 'gran_get_wall_force', 'f', stat, errmsg)) return
        st = c_gran_get_wall_force(sys%ptr, int(wall_id, c_int), f3)
        if (st == GRAN_OK) f = f3
        call check(sys, st, 'gran_get_wall_force', stat, errmsg)
    end subroutine gran_get_wall_force

    !> displacement(3) from where the wall was added and velocity(3), both optional.
    subroutine gran_get_wall_motion(sys, wall_id, displacement, velocity, stat, errmsg)
        type(gran_system_t), intent(in) :: sys
        integer, intent(in) :: wall_id
        real(c_double), intent(inout), optional :: displacement(:), velocity(:)
        integer, intent(out), optional :: stat
        character(len=*), intent(inout), optional :: errmsg
        character(len=*), parameter :: fn = 'gran_get_wall_motion'
        real(c_double) :: d(3), v(3)
        integer(c_int) :: st
        if (present(displacement)) then
            if (.not. len_ok(size(displacement), 3, fn, 'displacement', stat, errmsg)) return
        end if
        if (present(velocity)) then
            if (.not. len_ok(size(velocity), 3, fn, 'velocity', stat, errmsg)) return
        end if
        st = c_gran_get_wall_motion(sys%ptr, int(wall_id, c_int), d, v)
        if (st == GRAN_OK) then
            if (present(displacement)) displacement = d
            if (present(velocity)) velocity = v
        end if
        call check(sys, st, fn, stat, errmsg)
    end subroutine gran_get_wall_motion

    ! ---- insertion, removal, types -------------------------------------------------

    !> Up to n spheres at random, non-overlapping places in the region [lo(3), hi(3)],
    !> radii uniform in [rmin, rmax]; the same seed gives the same spheres. Optional: v(3)
    !> for all (zero when absent), ids(>= n) receiving the new ids, inserted their number.
    subroutine gran_insert_random(sys, lo, hi, n, rmin, rmax, density, seed, v, ids, inserted, &
            stat, errmsg)
        type(gran_system_t), intent(inout) :: sys
        real(c_double), intent(in) :: lo(:), hi(:)
        integer, intent(in) :: n
        real(c_double), intent(in) :: rmin, rmax, density
        integer(c_int64_t), intent(in) :: seed
        real(c_double), intent(in), target, optional :: v(:)
        integer(c_int64_t), intent(inout), target, contiguous, optional :: ids(:)
        integer, intent(out), optional :: inserted
        integer, intent(out), optional :: stat
        character(len=*), intent(inout), optional :: errmsg
        character(len=*), parameter :: fn = 'gran_insert_random'
        real(c_double) :: l(3), h(3)
        real(c_double), target :: v3(3)
        type(c_ptr) :: pv, pid
        integer(c_size_t) :: done
        character(len=32) :: b1, b2
        if (present(inserted)) inserted = 0
        if (.not. len_ok(size(lo), 3, fn, 'lo', stat, errmsg)) return
        if (.not. len_ok(size(hi), 3, fn, 'hi', stat, errmsg)) return
        if (n < 0) then
            write (b1, '(i0)') n
            call finish(GRAN_ERR_INVALID, fn, 'n = '//trim(b1)//' must be >= 0', stat, errmsg)
            return
        end if
        pv = c_null_ptr
        if (present(v)) then
            if (.not. len_ok(size(v), 3, fn, 'v', stat, errmsg)) return
            v3 = v
            pv = c_loc(v3)
        end if
        pid = c_null_ptr
        if (present(ids)) then
            if (size(ids) < n) then
                write (b1, '(i0)') size(ids)
                write (b2, '(i0)') n
                call finish(GRAN_ERR_INVALID, fn, 'ids has '//trim(b1)// &
                    ' elements; it needs room for n = '//trim(b2), stat, errmsg)
                return
            end if
            if (size(ids) > 0) pid = c_loc(ids)
        end if
        l = lo
        h = hi
        done = 0
        call check(sys, c_gran_insert_random(sys%ptr, l, h, int(n, c_size_t), rmin, rmax, &
            density, pv, seed, pid, done), fn, stat, errmsg)
        if (present(inserted)) inserted = int(done)
    end subroutine gran_insert_random

    !> Remove the particles ids(:), all-or-nothing; the others keep their ids.
    subroutine gran_remove_particles(sys, ids, stat, errmsg)
        type(gran_system_t), intent(inout) :: sys
        integer(c_int64_t), intent(in), target, contiguous :: ids(:)
        integer, intent(out), optional :: stat
        character(len=*), intent(inout), optional :: errmsg
        type(c_ptr) :: p
        p = c_null_ptr
        if (size(ids) > 0) p = c_loc(ids)
        call check(sys, c_gran_remove_particles(sys%ptr, int(size(ids), c_size_t), p), &
            'gran_remove_particles', stat, errmsg)
    end subroutine gran_remove_particles

    !> Remove every particle whose center lies in [lo(3), hi(3)); removed gets the number.
    subroutine gran_remove_in_region(sys, lo, hi, removed, stat, errmsg)
        type(gran_system_t), intent(inout) :: sys
        real(c_double), intent(in) :: lo(:), hi(:)
        integer, intent(out), optional :: removed
        integer, intent(out), optional :: stat
        character(len=*), intent(inout), optional :: errmsg
        real(c_double) :: l(3), h(3)
        integer(c_size_t) :: k
        if (present(removed)) removed = 0
        if (.not. len_ok(size(lo), 3, 'gran_remove_in_region', 'lo', stat, errmsg)) return
        if (.not. len_ok(size(hi), 3, 'gran_remove_in_region', 'hi', stat, errmsg)) return
        l = lo
        h = hi
        k = 0
        call check(sys, c_gran_remove_in_region(sys%ptr, l, h, k), 'gran_remove_in_region', &
            stat, errmsg)
        if (present(removed)) removed = int(k)
    end subroutine gran_remove_in_region

    !> types(gran_count(sys)) in id order.
    subroutine gran_set_types(sys, types, stat, errmsg)
        type(gran_system_t), intent(inout) :: sys
        integer(c_int32_t), intent(in), target, contiguous :: types(:)
        integer, intent(out), optional :: stat
        character(len=*), intent(inout), optional :: errmsg
        integer(c_int32_t), target :: dummy(1)
        if (size(types) == 0) then
            call check(sys, c_gran_set_types(sys%ptr, c_loc(dummy), 0_c_size_t), &
                'gran_set_types', stat, errmsg)
        else
            call check(sys, c_gran_set_types(sys%ptr, c_loc(types), int(size(types), c_size_t)), &
                'gran_set_types', stat, errmsg)
        end if
    end subroutine gran_set_types

    !> types(>= gran_count(sys)); the first gran_count(sys) are filled.
    subroutine gran_get_types(sys, types, stat, errmsg)
        type(gran_system_t), intent(in) :: sys
        integer(c_int32_t), intent(inout), target, contiguous :: types(:)
        integer, intent(out), optional :: stat
        character(len=*), intent(inout), optional :: errmsg
        integer(c_int32_t), target :: dummy(1)
        if (size(types) == 0) then
            call check(sys, c_gran_get_types(sys%ptr, c_loc(dummy), 0_c_size_t), &
                'gran_get_types', stat, errmsg)
        else
            call check(sys, c_gran_get_types(sys%ptr, c_loc(types), int(size(types), c_size_t)), &
                'gran_get_types', stat, errmsg)
        end if
    end subroutine gran_get_types

    !> Freeze or release every particle that has type particle_type now.
    subroutine gran_set_frozen_type(sys, particle_type, frozen, stat, errmsg)
        type(gran_system_t), intent(inout) :: sys
        integer, intent(in) :: particle_type
        logical, intent(in) :: frozen
        integer, intent(out), optional :: stat
        character(len=*), intent(inout), optional :: errmsg
        call check(sys, c_gran_set_frozen_type(sys%ptr, int(particle_type, c_int32_t), &
            merge(1_c_int, 0_c_int, frozen)), 'gran_set_frozen_type', stat, errmsg)
    end subroutine gran_set_frozen_type

    ! ---- external forces and the post-force callback -------------------------------

    !> Shared body of gran_set_external (which 1) and gran_add_forces (2): f(3,n) and
    !> torque(3,n) optional (absent: none), n = gran_count(sys).
    subroutine forces_call(sys, which, fn, f, torque, stat, errmsg)
        type(gran_system_t), intent(in) :: sys
        integer, intent(in) :: which
        character(len=*), intent(in) :: fn
        real(c_double), intent(in), target, contiguous, optional :: f(:, :), torque(:, :)
        integer, intent(out), optional :: stat
        character(len=*), intent(inout), optional :: errmsg
        type(c_ptr) :: pf, pt
        integer :: n
        integer(c_int) :: st
        n = int(gran_count(sys))
        pf = c_null_ptr
        pt = c_null_ptr
        if (present(f)) then
            if (.not. shape_ok(size(f, 1), size(f, 2), -1, fn, 'f', stat, errmsg)) return
            n = size(f, 2)
            if (n > 0) pf = c_loc(f)
        end if
        if (present(torque)) then
            if (present(f)) then
                if (.not. shape_ok(size(torque, 1), size(torque, 2), n, fn, 'torque', stat, &
                    errmsg)) return
            else
                if (.not. shape_ok(size(torque, 1), size(torque, 2), -1, fn, 'torque', stat, &
                    errmsg)) return
                n = size(torque, 2)
            end if
            if (n > 0) pt = c_loc(torque)
        end if
        if (which == 1) then
            st = c_gran_set_external(sys%ptr, pf, pt, int(n, c_size_t))
        else
            st = c_gran_add_forces(sys%ptr, pf, pt, int(n, c_size_t))
        end if
        call check(sys, st, fn, stat, errmsg)
    end subroutine forces_call

    !> Hold f(3,n) and torque(3,n) (either optional) on the particles, n = gran_count(sys),
    !> added at every force evaluation until changed or cleared.
    subroutine gran_set_external(sys, f, torque, stat, errmsg)
        type(gran_system_t), intent(inout) :: sys
        real(c_double), intent(in), contiguous, optional :: f(:, :), torque(:, :)
        integer, intent(out), optional :: stat
        character(len=*), intent(inout), optional :: errmsg
        call forces_call(sys, 1, 'gran_set_external', f, torque, stat, errmsg)
    end subroutine gran_set_external

    subroutine gran_clear_external(sys, stat, errmsg)
        type(gran_system_t), intent(inout) :: sys
        integer, intent(out), optional :: stat
        character(len=*), intent(inout), optional :: errmsg
        call check(sys, c_gran_clear_external(sys%ptr), 'gran_clear_external', stat, errmsg)
    end subroutine gran_clear_external

    !> Install fn (see gran_post_force_fn), called with user (default c_null_ptr) after
    !> every force evaluation; without fn, remove the callback.
    subroutine gran_set_post_force_callback(sys, fn, user, stat, errmsg)
        type(gran_system_t), intent(inout) :: sys
        procedure(gran_post_force_fn), optional :: fn
        type(c_ptr), intent(in), optional :: user
        integer, intent(out), optional :: stat
        character(len=*), intent(inout), optional :: errmsg
        type(c_funptr) :: pf
        type(c_ptr) :: pu
        pf = c_null_funptr
        if (present(fn)) pf = c_funloc(fn)
        pu = c_null_ptr
        if (present(user)) pu = user
        call check(sys, c_gran_set_post_force_callback(sys%ptr, pf, pu), &
            'gran_set_post_force_callback', stat, errmsg)
    end subroutine gran_set_post_force_callback

    !> From the post-force callback only: add f(3,n) and torque(3,n) (either optional) to
    !> the current force evaluation. sys is intent(in) so that gran_callback_system(sys)
    !> can be passed directly.
    subroutine gran_add_forces(sys, f, torque, stat, errmsg)
        type(gran_system_t), intent(in) :: sys
        real(c_double), intent(in), contiguous, optional :: f(:, :), torque(:, :)
        integer, intent(out), optional :: stat
        character(len=*), intent(inout), optional :: errmsg
        call forces_call(sys, 2, 'gran_add_forces', f, torque, stat, errmsg)
    end subroutine gran_add_forces

    !> Install fn (see gran_progress_fn), called with user (default c_null_ptr) after each
    !> step whose number is a multiple of every (>= 1, default 1) and after the last step
    !> of each gran_step call; without fn, remove the callback. It does not change the
    !> results of a run.
    subroutine gran_set_progress_callback(sys, fn, every, user, stat, errmsg)
        type(gran_system_t), intent(inout) :: sys
        procedure(gran_progress_fn), optional :: fn
        integer, intent(in), optional :: every
        type(c_ptr), intent(in), optional :: user
        integer, intent(out), optional :: stat
        character(len=*), intent(inout), optional :: errmsg
        type(c_funptr) :: pf
        type(c_ptr) :: pu
        integer(c_int64_t) :: n
        pf = c_null_funptr
        if (present(fn)) pf = c_funloc(fn)
        n = 1
        if (present(every)) n = int(every, c_int64_t)
        pu = c_null_ptr
        if (present(user)) pu = user
        call check(sys, c_gran_set_progress_callback(sys%ptr, pf, n, pu), &
            'gran_set_progress_callback', stat, errmsg)
    end subroutine gran_set_progress_callback

    !> The handle of the system a post-force callback is given as its sys argument. It
    !> borrows that system: never gran_destroy it.
    function gran_callback_system(ptr) result(sys)
        type(c_ptr), intent(in) :: ptr
        type(gran_system_t) :: sys
        sys%ptr = ptr
    end function gran_callback_system

    ! ---- contacts, energy budget, stress -------------------------------------------

    subroutine gran_track_contacts(sys, on, stat, errmsg)
        type(gran_system_t), intent(inout) :: sys
        logical, intent(in) :: on
        integer, intent(out), optional :: stat
        character(len=*), intent(inout), optional :: errmsg
        call check(sys, c_gran_track_contacts(sys%ptr, merge(1_c_int, 0_c_int, on)), &
            'gran_track_contacts', stat, errmsg)
    end subroutine gran_track_contacts

    !> Every contact of the last force evaluation, ordered particle pairs first (by i, j),
    !> then particle-wall contacts; contacts is allocated to their number (0 on failure).
    subroutine gran_get_contacts(sys, contacts, stat, errmsg)
        type(gran_system_t), intent(in) :: sys
        type(gran_contact_t), allocatable, target, intent(out) :: contacts(:)
        integer, intent(out), optional :: stat
        character(len=*), intent(inout), optional :: errmsg
        integer(c_size_t) :: n, filled
        integer(c_int) :: st
        n = 0
        st = c_gran_get_contacts(sys%ptr, c_null_ptr, 0_c_size_t, n)
        if (st /= GRAN_OK) n = 0
        allocate (contacts(n))
        if (n > 0) st = c_gran_get_contacts(sys%ptr, c_loc(contacts), n, filled)
        call check(sys, st, 'gran_get_contacts', stat, errmsg)
    end subroutine gran_get_contacts

    !> shear(3) of the pair (i, j), oriented for the normal from j to i; zero if apart.
    subroutine gran_get_contact_history(sys, i, j, shear, stat, errmsg)
        type(gran_system_t), intent(in) :: sys
        integer(c_int64_t), intent(in) :: i, j
        real(c_double), intent(inout) :: shear(:)
        integer, intent(out), optional :: stat
        character(len=*), intent(inout), optional :: errmsg
        real(c_double) :: s3(3)
        integer(c_int) :: st
        if (.not. len_ok(size(shear), 3, 'gran_get_contact_history', 'shear', stat, errmsg)) return
        st = c_gran_get_contact_history(sys%ptr, i, j, s3)
        if (st == GRAN_OK) shear = s3
        call check(sys, st, 'gran_get_contact_history', stat, errmsg)
    end subroutine gran_get_contact_history

    !> Set the shear(3) of the pair (i, j) for the next step.
    subroutine gran_set_contact_history(sys, i, j, shear, stat, errmsg)
        type(gran_system_t), intent(inout) :: sys
        integer(c_int64_t), intent(in) :: i, j
        real(c_double), intent(in) :: shear(:)
        integer, intent(out), optional :: stat
        character(len=*), intent(inout), optional :: errmsg
        real(c_double) :: s3(3)
        if (.not. len_ok(size(shear), 3, 'gran_set_contact_history', 'shear', stat, errmsg)) return
        s3 = shear
        call check(sys, c_gran_set_contact_history(sys%ptr, i, j, s3), &
            'gran_set_contact_history', stat, errmsg)
    end subroutine gran_set_contact_history

    !> shear(3) of particle id on a wall; zero if they do not touch.
    subroutine gran_get_wall_contact_history(sys, id, wall_id, shear, stat, errmsg)
        type(gran_system_t), intent(in) :: sys
        integer(c_int64_t), intent(in) :: id
        integer, intent(in) :: wall_id
        real(c_double), intent(inout) :: shear(:)
        integer, intent(out), optional :: stat
        character(len=*), intent(inout), optional :: errmsg
        character(len=*), parameter :: fn = 'gran_get_wall_contact_history'
        real(c_double) :: s3(3)
        integer(c_int) :: st
        if (.not. len_ok(size(shear), 3, fn, 'shear', stat, errmsg)) return
        st = c_gran_get_wall_contact_history(sys%ptr, id, int(wall_id, c_int), s3)
        if (st == GRAN_OK) shear = s3
        call check(sys, st, fn, stat, errmsg)
    end subroutine gran_get_wall_contact_history

    subroutine gran_set_wall_contact_history(sys, id, wall_id, shear, stat, errmsg)
        type(gran_system_t), intent(inout) :: sys
        integer(c_int64_t), intent(in) :: id
        integer, intent(in) :: wall_id
        real(c_double), intent(in) :: shear(:)
        integer, intent(out), optional :: stat
        character(len=*), intent(inout), optional :: errmsg
        character(len=*), parameter :: fn = 'gran_set_wall_contact_history'
        real(c_double) :: s3(3)
        if (.not. len_ok(size(shear), 3, fn, 'shear', stat, errmsg)) return
        s3 = shear
        call check(sys, c_gran_set_wall_contact_history(sys%ptr, id, int(wall_id, c_int), s3), &
            fn, stat, errmsg)
    end subroutine gran_set_wall_contact_history

    subroutine gran_get_energy_budget(sys, e, stat, errmsg)
        type(gran_system_t), intent(in) :: sys
        type(gran_energy_t), intent(out) :: e
        integer, intent(out), optional :: stat
        character(len=*), intent(inout), optional :: errmsg
        e = gran_energy_t(0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0)
        call check(sys, c_gran_get_energy_budget(sys%ptr, e), 'gran_get_energy_budget', &
            stat, errmsg)
    end subroutine gran_get_energy_budget

    !> s(6): the pressure tensor xx, yy, zz, xy, xz, yz (compression positive).
    subroutine gran_get_stress(sys, s, stat, errmsg)
        type(gran_system_t), intent(in) :: sys
        real(c_double), intent(inout) :: s(:)
        integer, intent(out), optional :: stat
        character(len=*), intent(inout), optional :: errmsg
        real(c_double) :: s6(6)
        integer(c_int) :: st
        if (.not. len_ok(size(s), 6, 'gran_get_stress', 's', stat, errmsg)) return
        st = c_gran_get_stress(sys%ptr, s6)
        if (st == GRAN_OK) s = s6
        call check(sys, st, 'gran_get_stress', stat, errmsg)
    end subroutine gran_get_stress

end module gran
