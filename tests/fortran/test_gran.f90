! test_gran.f90: tests of the Fortran binding (module gran). No framework: each check
! prints PASS/FAIL; the last line is "N passed, M failed" and any failure ends in
! ERROR STOP 1. Run with the argument "errorstop" it makes one failing call without
! stat, which must stop the program; the normal run checks that by running itself.
program test_gran
    use, intrinsic :: iso_c_binding
    use, intrinsic :: ieee_arithmetic, only: ieee_value, ieee_quiet_nan
    use gran
    implicit none

    integer :: npass = 0, nfail = 0
    character(len=512) :: arg
    !> the test sphere (density 1) and the distance of a pressed pair (make_pressed_pair)
    real(c_double), parameter :: r0 = 0.5d0, d0 = 0.99d0
    real(c_double), parameter :: mass = 4d0 / 3d0 * acos(-1d0) * r0**3

    !> What progress_callback records (user points to one). It is declared again there:
    !> bind(c) types of the same name and components are the same type.
    type, bind(c) :: progress_log_t
        integer(c_int) :: calls, stop_at ! reports so far, the one that stops (0: none)
        type(gran_progress_t) :: reports(8)
    end type progress_log_t

    interface
        function push_callback(sys, user) bind(c) result(r)
            import :: c_ptr, c_int
            type(c_ptr), value :: sys, user
            integer(c_int) :: r
        end function push_callback
        function progress_callback(progress, user) bind(c) result(r)
            import :: c_ptr, c_int, gran_progress_t
            type(gran_progress_t), intent(in) :: progress
            type(c_ptr), value :: user
            integer(c_int) :: r
        end function progress_callback
    end interface

    if (command_argument_count() >= 1) then
        call get_command_argument(1, arg)
        if (trim(arg) == 'errorstop') call error_stop_child()
    end if

    call test_version()
    call test_collision()
    call test_layout()
    call test_bad_input()
    call test_destroyed()
    call test_error_stop()
    call test_struct_layout()
    call test_floor_wall()
    call test_wall_contact_history()
    call test_moving_floor()
    call test_cylinder_wall()
    call test_bad_walls()
    call test_insert_remove_types()
    call test_external_and_callback()
    call test_contacts_and_stress()
    call test_energy_budget()
    call test_checkpoints()
    call test_lammps_data()
    call test_dump_and_vtk()
    call test_progress()

    write (*, '(i0,a,i0,a)') npass, ' passed, ', nfail, ' failed'
    if (nfail > 0) error stop 1

contains

    subroutine expect(ok, what)
        logical, intent(in) :: ok
        character(len=*), intent(in) :: what
        if (ok) then
            npass = npass + 1
            write (*, '(a)') 'PASS '//what
        else
            nfail = nfail + 1
            write (*, '(a)') 'FAIL '//what
        end if
    end subroutine expect

    !> stat must be `want` and errmsg must contain `needle`.
    subroutine expect_err(stat, want, errmsg, needle, what)
        integer, intent(in) :: stat, want
        character(len=*), intent(in) :: errmsg, needle, what
        call expect(stat == want .and. len_trim(errmsg) > 0 .and. index(errmsg, needle) > 0, &
            what//' ['//trim(errmsg)//']')
    end subroutine expect_err

    subroutine test_version()
        character(len=32) :: v
        write (v, '(i0,".",i0,".",i0)') GRAN_VERSION_MAJOR, GRAN_VERSION_MINOR, GRAN_VERSION_PATCH
        call expect(gran_version_number() == GRAN_BINDING_VERSION_NUMBER, 'version number')
        call expect(gran_version_string() == trim(v), 'version string '//gran_version_string())
        call expect(gran_status_string(GRAN_OK) /= '' .and. &
            gran_status_string(GRAN_ERR_INVALID) /= gran_status_string(GRAN_OK), 'status strings')
        call expect(gran_model_name(GRAN_HOOKE_HISTORY) == 'gran/hooke/history', 'model name')
    end subroutine test_version

    !> Two spheres, head on, Hooke without history: e = exp(-gamma_n pi / (2 omega)).
    subroutine test_collision()
        real(c_double), parameter :: pi = acos(-1.0_c_double)
        real(c_double), parameter :: kn = 2000, gamma_n = 20, r = 0.5_c_double
        type(gran_system_t) :: sys
        real(c_double) :: x(3, 2), v(3, 2), rad(2), dens(2), m(2), meff, omega, tc, dt
        real(c_double) :: e_expect, e_got, ket, ker
        integer(c_int64_t) :: ids(2)
        integer :: model, st
        character(len=256) :: msg

        call gran_create(sys)
        call gran_set_box(sys, [-5d0, -5d0, -5d0], [5d0, 5d0, 5d0], [.false., .false., .false.])
        call gran_model_from_name('hooke', model)
        call expect(model == GRAN_HOOKE, 'model_from_name hooke')
        call gran_set_pair_style(sys, model, kn, gamma_n, 0.5d0, 1)
        x = reshape([-0.55d0, 0d0, 0d0, 0.55d0, 0d0, 0d0], [3, 2])
        v = reshape([0.5d0, 0d0, 0d0, -0.5d0, 0d0, 0d0], [3, 2])
        rad = r
        dens = 1
        call gran_add_particles(sys, x, rad, dens, v=v, ids=ids)
        call expect(all(ids == [0_c_int64_t, 1_c_int64_t]), 'ids 0, 1')
        call gran_get_masses(sys, m)
        call expect(abs(m(1) - 4d0 / 3d0 * pi * r**3) < 1d-12, 'mass = 4/3 pi r^3 rho')
        meff = m(1) * m(2) / (m(1) + m(2))
        omega = sqrt(kn / meff - gamma_n**2 / 4)
        tc = pi / omega
        dt = tc / 200
        e_expect = exp(-gamma_n * pi / (2 * omega))
        call gran_set_timestep(sys, dt)
        call gran_set_threads(sys, 1)
        call gran_step(sys, nint(0.4d0 / dt))
        call gran_get_velocities(sys, v)
        e_got = (v(1, 2) - v(1, 1)) / 1.0d0
        write (msg, '(a,f10.6,a,f10.6)') 'restitution ', e_got, ' expected ', e_expect
        call expect(abs(e_got - e_expect) < 0.005d0 * e_expect, trim(msg))
        call expect(gran_contact_count(sys) == 0, 'separated after collision')
        call expect(gran_current_step(sys) == nint(0.4d0 / dt, c_int64_t), 'current step')
        call expect(abs(gran_current_time(sys) - nint(0.4d0 / dt) * dt) < 1d-9, 'current time')
        call gran_get_energy(sys, ket, ker, stat=st)
        call expect(st == GRAN_OK .and. abs(ket - 0.5d0 * sum(spread(m, 1, 3) * v**2)) < 1d-12, &
            'kinetic energy')
        call gran_destroy(sys)
        call gran_destroy(sys) ! idempotent
        call expect(.not. gran_associated(sys), 'destroy nulls the handle')
    end subroutine test_collision

    !> Positions come back as x(3,n), in id order; all getters work.
    subroutine test_layout()
        type(gran_system_t) :: sys
        real(c_double) :: x(3, 3), y(3, 4), f(3, 3), t(3, 3), w(3, 3), rad(3), dens(3), r(3)
        integer(c_int64_t) :: ids(3)
        integer(c_int32_t) :: img(3, 3)
        logical :: frz
        integer :: st
        x = reshape([1d0, 2d0, 3d0, 4d0, 5d0, 6d0, 7d0, 8d0, 9d0], [3, 3])
        rad = [0.1d0, 0.2d0, 0.3d0]
        dens = 1
        call gran_create(sys)
        call gran_set_box(sys, [0d0, 0d0, 0d0], [10d0, 10d0, 10d0], [.true., .false., .false.])
        call gran_add_particles(sys, x, rad, dens)
        call expect(gran_count(sys) == 3, 'count 3')
        y = -1
        call gran_get_positions(sys, y, stat=st)
        call expect(st == 0 .and. all(y(:, 1:3) == x) .and. all(y(:, 4) == -1), &
            'positions in x(3,n) layout, extra capacity untouched')
        call gran_get_ids(sys, ids)
        call expect(all(ids == [0, 1, 2]), 'get_ids')
        call gran_get_radii(sys, r)
        call expect(all(r == rad), 'get_radii')
        call gran_get_images(sys, img)
        call expect(all(img == 0), 'get_images')
        x(1, 2) = 14 ! unwrapped on periodic x: wraps to 4 with image 1
        call gran_set_positions(sys, x)
        call gran_get_images(sys, img)
        call gran_get_positions(sys, y)
        call expect(img(1, 2) == 1 .and. abs(y(1, 2) - 4) < 1d-12, 'periodic wrap and image')
        w = 0
        w(3, 1) = 2
        call gran_set_omegas(sys, w)
        call gran_set_velocities(sys, w)
        call gran_get_omegas(sys, t)
        call expect(t(3, 1) == 2, 'set/get omegas')
        call gran_set_frozen(sys, 2_c_int64_t, .true.)
        call gran_get_frozen(sys, 2_c_int64_t, frz)
        call expect(frz, 'frozen flag')
        call gran_set_gravity(sys, [0d0, 0d0, -1d0])
        call gran_set_skin(sys, 0.2d0)
        call gran_set_tangential(sys, 100d0, 1d0)
        call gran_set_limit_damping(sys, .true.)
        call gran_set_pair_style(sys, 'gran/hertz/history', 1000d0, 1d0, 0.5d0, 0)
        call gran_set_timestep(sys, 1d-4)
        call gran_step(sys, 10_c_int64_t)
        call gran_get_forces(sys, f)
        call gran_get_torques(sys, t)
        call gran_get_velocities(sys, w)
        call expect(all(f(:, 3) == 0) .and. &
            abs(f(3, 1) + 4d0 / 3d0 * acos(-1d0) * 0.001d0) < 1d-12, &
            'forces: gravity, zero on frozen')
        call expect(gran_neighbor_count(sys) == 0, 'neighbor count')
        call gran_destroy(sys)
    end subroutine test_layout

    subroutine test_bad_input()
        type(gran_system_t) :: sys
        real(c_double) :: x2(2, 2), x(3, 2), rad(2), dens(2), rad3(3), v(3, 3), y(3, 1)
        integer :: st, model
        character(len=300) :: msg
        logical :: frz
        x = reshape([1d0, 1d0, 1d0, 3d0, 3d0, 3d0], [3, 2])
        x2 = 1
        rad = 0.5d0
        rad3 = 0.5d0
        dens = 1
        v = 0
        call gran_create(sys, stat=st, errmsg=msg)
        call expect(st == GRAN_OK, 'create with stat')
        call gran_set_box(sys, [0d0, 0d0, 0d0], [5d0, 5d0, 5d0], [.false., .false., .false.])

        msg = ''
        call gran_add_particles(sys, x2, rad, dens, stat=st, errmsg=msg)
        call expect_err(st, GRAN_ERR_INVALID, msg, 'x must have shape (3,n)', 'x(2,n) rejected')
        msg = ''
        call gran_add_particles(sys, x, rad3, dens, stat=st, errmsg=msg)
        call expect_err(st, GRAN_ERR_INVALID, msg, 'radius', 'mismatched radius size rejected')
        msg = ''
        call gran_add_particles(sys, x, rad, dens, v=v, stat=st, errmsg=msg)
        call expect_err(st, GRAN_ERR_INVALID, msg, 'v has 3', 'mismatched v size rejected')
        msg = ''
        call gran_set_box(sys, [0d0, 0d0], [5d0, 5d0, 5d0], [.false., .false., .false.], st, msg)
        call expect_err(st, GRAN_ERR_INVALID, msg, 'lo', 'lo(2) rejected')
        rad(2) = ieee_value(rad(2), ieee_quiet_nan)
        msg = ''
        call gran_add_particles(sys, x, rad, dens, stat=st, errmsg=msg)
        call expect_err(st, GRAN_ERR_INVALID, msg, '', 'NaN radius rejected')
        call expect(gran_count(sys) == 0, 'failed add changed nothing')
        rad(2) = 0.5d0
        call gran_add_particles(sys, x, rad, dens, stat=st)
        call expect(st == GRAN_OK .and. gran_count(sys) == 2, 'good add after failures')
        msg = ''
        call gran_set_pair_style(sys, 'gran/bogus', 1d3, 1d0, 0.5d0, 1, stat=st, errmsg=msg)
        call expect_err(st, GRAN_ERR_INVALID, msg, 'gran/bogus', 'unknown model name rejected')
        msg = ''
        model = -7
        call gran_model_from_name('nonsense', model, stat=st, errmsg=msg)
        call expect_err(st, GRAN_ERR_INVALID, msg, 'nonsense', 'model_from_name unknown')
        msg = ''
        call gran_set_pair_style(sys, 42, 1d3, 1d0, 0.5d0, 1, stat=st, errmsg=msg)
        call expect_err(st, GRAN_ERR_INVALID, msg, '', 'unknown model number rejected')
        msg = ''
        call gran_set_frozen(sys, 99_c_int64_t, .true., stat=st, errmsg=msg)
        call expect_err(st, GRAN_ERR_RANGE, msg, '', 'unknown id (set_frozen)')
        msg = ''
        call gran_get_frozen(sys, -1_c_int64_t, frz, stat=st, errmsg=msg)
        call expect_err(st, GRAN_ERR_RANGE, msg, '', 'unknown id (get_frozen)')
        msg = ''
        call gran_get_positions(sys, y, stat=st, errmsg=msg)
        call expect_err(st, GRAN_ERR_RANGE, msg, '', 'buffer too small')
        msg = ''
        call gran_set_positions(sys, v, stat=st, errmsg=msg)
        call expect_err(st, GRAN_ERR_RANGE, msg, '', 'set_positions with n /= count')
        msg = ''
        call gran_set_timestep(sys, -1d0, stat=st, errmsg=msg)
        call expect_err(st, GRAN_ERR_INVALID, msg, '', 'negative dt')
        call expect(gran_last_error(sys) == trim(msg), 'gran_last_error = errmsg')
        msg = ''
        call gran_step(sys, 1, stat=st, errmsg=msg)
        call expect_err(st, GRAN_ERR_STATE, msg, '', 'step before timestep/pair style')
        msg = 'untouched'
        call gran_set_skin(sys, 0.1d0, stat=st, errmsg=msg)
        call expect(st == GRAN_OK .and. msg == 'untouched', 'success: stat 0, errmsg unchanged')
        call gran_destroy(sys)
    end subroutine test_bad_input

    subroutine test_destroyed()
        type(gran_system_t) :: sys, never
        real(c_double) :: y(3, 1), ke, kr
        integer :: st
        character(len=300) :: msg
        call gran_create(sys)
        call gran_destroy(sys)
        msg = ''
        call gran_set_timestep(sys, 1d-3, stat=st, errmsg=msg)
        call expect_err(st, GRAN_ERR_INVALID, msg, '', 'destroyed system: set_timestep')
        msg = ''
        call gran_get_positions(sys, y, stat=st, errmsg=msg)
        call expect_err(st, GRAN_ERR_INVALID, msg, '', 'destroyed system: get_positions')
        msg = ''
        call gran_get_energy(never, ke, kr, stat=st, errmsg=msg)
        call expect_err(st, GRAN_ERR_INVALID, msg, '', 'never-created system: get_energy')
        msg = ''
        call gran_step(never, 1, stat=st, errmsg=msg)
        call expect_err(st, GRAN_ERR_INVALID, msg, '', 'never-created system: step')
        call expect(gran_count(sys) == 0 .and. gran_current_step(sys) == 0 .and. &
            gran_current_time(sys) == 0 .and. gran_contact_count(sys) == 0, &
            'destroyed system: queries give 0')
        call gran_destroy(never)
    end subroutine test_destroyed

    !> Runs this program with "errorstop"; it must fail and say "libgran: gran_set_timestep:".
    subroutine test_error_stop()
        character(len=1024) :: self
        integer :: ex, cmd, u, ios
        character(len=512) :: line
        logical :: found
        call get_command_argument(0, self)
        call execute_command_line(trim(self)//' errorstop 2> test_gran_errorstop.log', &
            exitstat=ex, cmdstat=cmd)
        found = .false.
        open (newunit=u, file='test_gran_errorstop.log', status='old', action='read', iostat=ios)
        if (ios == 0) then
            do
                read (u, '(a)', iostat=ios) line
                if (ios /= 0) exit
                if (index(line, 'libgran: gran_set_timestep:') > 0) found = .true.
            end do
            close (u, status='delete')
        end if
        call expect(cmd == 0 .and. ex /= 0 .and. found, 'no stat: failure is an error stop')
    end subroutine test_error_stop

    subroutine error_stop_child()
        type(gran_system_t) :: sys
        call gran_create(sys)
        call gran_set_timestep(sys, -1d0) ! no stat: must error stop
        write (*, '(a)') 'error: still running after a failed call without stat'
        call gran_destroy(sys)
        stop 0
    end subroutine error_stop_child

    ! ---- the 0.2 API -----------------------------------------------------------------

    !> One sphere (radius r0, density 1) just touching a floor (wall 0 at z = 0) under
    !> gravity -g z; x, y periodic. sqrt(kn/m) = 138 and gamma_n/2 = 100: contacts settle
    !> to rounding within 2000 steps, and dt is 1/165 of the contact time.
    subroutine make_floor(sys, g, xmu)
        type(gran_system_t), intent(out) :: sys
        real(c_double), intent(in) :: g, xmu
        integer :: w
        call gran_create(sys)
        call gran_set_box(sys, [0d0, 0d0, 0d0], [10d0, 10d0, 10d0], [.true., .true., .false.])
        call gran_set_timestep(sys, 2d-4)
        call gran_set_pair_style(sys, GRAN_HOOKE_HISTORY, 1d4, 200d0, xmu, 1)
        call gran_set_gravity(sys, [0d0, 0d0, -g])
        call gran_add_wall_plane(sys, 2, 0d0, 1, w)
        call gran_add_particles(sys, reshape([5d0, 5d0, r0], [3, 1]), [r0], [1d0])
    end subroutine make_floor

    !> Two spheres d0 apart along x, held at overlap 2 r0 - d0 by opposite forces
    !> kn (2 r0 - d0), so that they stay at rest (to rounding).
    subroutine make_pressed_pair(sys, model)
        type(gran_system_t), intent(out) :: sys
        integer, intent(in) :: model
        real(c_double) :: f
        call gran_create(sys)
        call gran_set_box(sys, [0d0, 0d0, 0d0], [4d0, 4d0, 4d0], [.false., .false., .false.])
        call gran_set_timestep(sys, 1d-4)
        call gran_set_pair_style(sys, model, 1d4, 50d0, 0.5d0, 1)
        call gran_add_particles(sys, reshape([1.5d0, 2d0, 2d0, 1.5d0 + d0, 2d0, 2d0], [3, 2]), &
            [r0, r0], [1d0, 1d0])
        f = 1d4 * (2 * r0 - d0)
        call gran_set_external(sys, reshape([f, 0d0, 0d0, -f, 0d0, 0d0], [3, 2]))
    end subroutine make_pressed_pair

    subroutine test_struct_layout()
        type(gran_contact_t) :: c
        type(gran_energy_t) :: e
        type(gran_progress_t) :: p
        call expect(c_sizeof(c) == 248, 'sizeof(gran_contact_t) = 248')
        call expect(c_sizeof(e) == 14 * 8, 'sizeof(gran_energy_t) = 14 doubles')
        call expect(c_sizeof(p) == 7 * 8, 'sizeof(gran_progress_t) = 7 members of 8 bytes')
    end subroutine test_struct_layout

    !> Resting on a floor with its own law (kn_w) under a held tangential force F < xmu m g
    !> and the torque -r0 F y that keeps it from rolling: overlap m g / kn_w, the wall's
    !> tangential spring carries F (shear F / kt along x), and the wall feels (F, 0, -m g).
    !> 1e-9 on the overlap covers rounding, 1e-6 on the shear a tangential mode not quite
    !> died out after 5000 steps (measured 2e-9).
    subroutine test_floor_wall()
        real(c_double), parameter :: knw = 3d4, kt = 1d3, g = 1
        type(gran_system_t) :: sys
        type(gran_contact_t), allocatable :: cs(:)
        real(c_double) :: x(3, 1), fw(3), shear(3), d(3), v(3), f
        call make_floor(sys, g, 0.5d0)
        call gran_set_wall_pair_style(sys, 0, 'gran/hooke/history', knw, 300d0, 0.5d0, 1)
        call gran_set_wall_tangential(sys, 0, kt, 100d0)
        f = 0.1d0 * mass
        call gran_set_external(sys, reshape([f, 0d0, 0d0], [3, 1]), &
            reshape([0d0, -r0 * f, 0d0], [3, 1]))
        call gran_track_contacts(sys, .true.)
        call gran_step(sys, 5000)
        call gran_get_positions(sys, x)
        call expect(abs((r0 - x(3, 1)) / (mass * g / knw) - 1) < 1d-9, 'floor: overlap m g / kn_w')
        call gran_get_wall_force(sys, 0, fw)
        call expect(abs(fw(1) / f - 1) < 1d-6 .and. fw(2) == 0 .and. &
            abs(fw(3) / (-mass * g) - 1) < 1d-12, 'floor: wall force (F, 0, -m g)')
        call gran_get_wall_contact_history(sys, 0_c_int64_t, 0, shear)
        call expect(abs(shear(1) / (f / kt) - 1) < 1d-6 .and. all(shear(2:3) == 0), &
            'floor: static friction spring F / kt')
        call gran_get_contacts(sys, cs)
        call expect(size(cs) == 1, 'floor: one contact')
        call expect(cs(1)%kind == GRAN_CONTACT_WALL .and. cs(1)%i == 0 .and. cs(1)%j == 0 .and. &
            cs(1)%sliding == 0 .and. all(cs(1)%normal == [0d0, 0d0, 1d0]) .and. &
            abs(cs(1)%overlap - (r0 - x(3, 1))) < 1d-15 .and. &
            all(abs(cs(1)%force + fw) < 1d-15), 'floor: contact record')
        call gran_get_wall_motion(sys, 0, d, v)
        call expect(all(d == 0) .and. all(v == 0) .and. gran_wall_count(sys) == 1, &
            'floor: still wall')
        call gran_destroy(sys)
    end subroutine test_floor_wall

    !> Shear s set on a sphere at rest on the floor: the next step's spring force is
    !> -kt s', s' = s (1 - 7 kt dt^2 / (4 m)): in the step's update s += v_t dt, the spring
    !> has accelerated the contact point at (7/2) kt s / m for half a step (1e-6).
    subroutine test_wall_contact_history()
        real(c_double), parameter :: kt = 2d4 / 7, dt = 2d-4, s0 = 1d-5
        type(gran_system_t) :: sys
        type(gran_contact_t), allocatable :: cs(:)
        real(c_double) :: s1, shear(3)
        call make_floor(sys, 1d0, 0.5d0)
        call gran_step(sys, 2000)
        call gran_track_contacts(sys, .true.)
        call gran_set_wall_contact_history(sys, 0_c_int64_t, 0, [s0, 0d0, 0d0])
        call gran_step(sys, 1)
        s1 = s0 * (1 - 7 * kt * dt**2 / (4 * mass))
        call gran_get_contacts(sys, cs)
        call gran_get_wall_contact_history(sys, 0_c_int64_t, 0, shear)
        call expect(abs(cs(1)%tangential_elastic(1) / (-kt * s1) - 1) < 1d-6 .and. &
            abs(shear(1) / s1 - 1) < 1d-6, 'wall contact history: spring force -kt s''')
        call gran_destroy(sys)
    end subroutine test_wall_contact_history

    !> On a floor sliding at V along x, friction spins the sphere up until it rolls; its
    !> angular momentum about the contact line is conserved, m v r0 + I w_y = 0, so rolling
    !> (v - r0 w_y = V) gives v = 2V/7, w_y = -5V/(7 r0); settled to rounding (1e-9).
    !> Then a wiggle of the floor: displacement A - A cos(2 pi t/T) from the call (1e-12).
    subroutine test_moving_floor()
        real(c_double), parameter :: vs = 0.5d0, a = 2d-3, period = 0.5d0, dt = 2d-4
        real(c_double), parameter :: two_pi = 2 * acos(-1d0)
        type(gran_system_t) :: sys
        real(c_double) :: v(3, 1), w(3, 1), d(3), t
        call make_floor(sys, 1d0, 0.5d0)
        call gran_set_wall_shear(sys, 0, 0, vs)
        call gran_step(sys, 5000)
        call gran_get_velocities(sys, v)
        call gran_get_omegas(sys, w)
        call expect(abs(v(1, 1) - 2 * vs / 7) < 1d-9 .and. abs(w(2, 1) + 5 * vs / (7 * r0)) < 1d-9, &
            'shear belt: v = 2V/7, w = -5V/(7R)')
        call gran_set_wall_shear(sys, 0, 0, 0d0)
        call gran_set_wall_wiggle(sys, 0, 2, a, period)
        call gran_step(sys, 300)
        t = 300 * dt
        call gran_get_wall_motion(sys, 0, displacement=d)
        call expect(all(d(1:2) == 0) .and. abs(d(3) - (a - a * cos(two_pi * t / period))) < 1d-12, &
            'wiggle: displacement A - A cos(2 pi t / T)')
        call gran_destroy(sys)
    end subroutine test_moving_floor

    !> A sphere pressed outward by a held force F against a z-cylinder of radius rc comes to
    !> rest at overlap F/kn (1e-12: rounding), and the wall feels F.
    subroutine test_cylinder_wall()
        real(c_double), parameter :: kn = 1d4, f = 2, rc = 2
        type(gran_system_t) :: sys
        real(c_double) :: x(3, 1), fw(3)
        integer :: w
        call gran_create(sys)
        call gran_set_box(sys, [0d0, 0d0, 0d0], [10d0, 10d0, 10d0], [.false., .false., .true.])
        call gran_set_timestep(sys, 2d-4)
        call gran_set_pair_style(sys, GRAN_HOOKE, kn, 200d0, 0d0, 1)
        call gran_add_wall_cylinder(sys, 2, 5d0, 5d0, rc, w)
        call gran_add_particles(sys, reshape([5 + rc - r0, 5d0, 5d0], [3, 1]), [r0], [1d0])
        call gran_set_external(sys, reshape([f, 0d0, 0d0], [3, 1]))
        call gran_step(sys, 3000)
        call gran_get_positions(sys, x)
        call gran_get_wall_force(sys, w, fw)
        call expect(abs(x(1, 1) - (5 + rc - r0 + f / kn)) < 1d-12 .and. &
            abs(fw(1) - f) < 1d-10 .and. all(fw(2:3) == 0), 'cylinder: overlap F/kn, wall force F')
        call gran_destroy(sys)
    end subroutine test_cylinder_wall

    subroutine test_bad_walls()
        type(gran_system_t) :: sys
        real(c_double) :: f2(2), fw(3)
        integer :: st, w
        character(len=300) :: msg
        call make_floor(sys, 1d0, 0.5d0)
        msg = ''
        w = -7
        call gran_add_wall_plane(sys, 3, 0d0, 1, w, stat=st, errmsg=msg)
        call expect_err(st, GRAN_ERR_INVALID, msg, 'axis', 'plane axis 3 rejected')
        msg = ''
        call gran_add_wall_cylinder(sys, 0, 1d0, 1d0, -1d0, stat=st, errmsg=msg)
        call expect_err(st, GRAN_ERR_INVALID, msg, 'radius', 'cylinder radius -1 rejected')
        msg = ''
        call gran_set_wall_shear(sys, 0, 2, 1d0, stat=st, errmsg=msg)
        call expect_err(st, GRAN_ERR_INVALID, msg, 'axis', 'shear along the normal rejected')
        msg = ''
        call gran_set_wall_tangential(sys, 0, 1d0, 1d0, stat=st, errmsg=msg)
        call expect_err(st, GRAN_ERR_STATE, msg, 'gran_set_wall_pair_style', &
            'wall tangential without own law')
        msg = ''
        call gran_set_wall_pair_style(sys, 5, GRAN_HOOKE, 1d0, 0d0, 0d0, 1, stat=st, errmsg=msg)
        call expect_err(st, GRAN_ERR_RANGE, msg, 'wall', 'unknown wall id')
        msg = ''
        call gran_set_wall_pair_style(sys, 0, 'gran/bogus', 1d0, 0d0, 0d0, 1, stat=st, errmsg=msg)
        call expect_err(st, GRAN_ERR_INVALID, msg, 'gran/bogus', 'unknown wall style name')
        msg = ''
        call gran_get_wall_force(sys, 0, f2, stat=st, errmsg=msg)
        call expect_err(st, GRAN_ERR_INVALID, msg, 'f has 2', 'wall force f(2) rejected')
        msg = ''
        call gran_get_wall_force(sys, 9, fw, stat=st, errmsg=msg)
        call expect_err(st, GRAN_ERR_RANGE, msg, 'wall', 'wall force of unknown wall')
        call expect(gran_wall_count(sys) == 1 .and. w == -1, 'failed wall calls changed nothing')
        call gran_destroy(sys)
    end subroutine test_bad_walls

    !> insert_random: 30 spheres in the region, above a floor at z = 1, inside a cylinder of
    !> radius 1.9 (0.1 from the periodic faces, so images need no check), overlapping
    !> nothing (1e-12: rounding). Removal keeps ids; types freeze a group; the free ones
    !> fall as v = g t exactly (constant force in velocity Verlet; 1e-15: rounding).
    subroutine test_insert_remove_types()
        type(gran_system_t) :: sys
        integer(c_int64_t) :: ids(30), left(28)
        integer(c_int32_t) :: types(30), got(30)
        real(c_double) :: x(3, 30), r(30), v(3, 28), x0(3, 28), x1(3, 28)
        integer :: k, j, n, st, removed
        logical :: ok
        character(len=300) :: msg
        call gran_create(sys)
        call gran_set_box(sys, [0d0, 0d0, 0d0], [4d0, 4d0, 10d0], [.true., .true., .false.])
        call gran_set_timestep(sys, 1d-4)
        call gran_set_pair_style(sys, GRAN_HOOKE_HISTORY, 1d4, 100d0, 0.5d0, 1)
        call gran_add_wall_plane(sys, 2, 1d0, 1)
        call gran_add_wall_cylinder(sys, 2, 2d0, 2d0, 1.9d0)
        call gran_insert_random(sys, [0d0, 0d0, 0d0], [4d0, 4d0, 6d0], 30, 0.2d0, 0.3d0, 1d0, &
            3_c_int64_t, ids=ids, inserted=n)
        call expect(n == 30 .and. all(ids == [(int(k, c_int64_t), k = 0, 29)]), 'inserted 30')
        call gran_get_positions(sys, x)
        call gran_get_radii(sys, r)
        ok = all(r >= 0.2d0 .and. r <= 0.3d0) .and. all(x(3, :) - r >= 1 - 1d-12) .and. &
            all(x(3, :) + r <= 6 + 1d-12) .and. &
            all(sqrt((x(1, :) - 2)**2 + (x(2, :) - 2)**2) + r <= 1.9d0 + 1d-12)
        do k = 2, 30
            do j = 1, k - 1
                ok = ok .and. norm2(x(:, k) - x(:, j)) >= r(k) + r(j) - 1d-12
            end do
        end do
        call expect(ok, 'inserted spheres overlap nothing')
        msg = ''
        call gran_insert_random(sys, [0d0, 0d0, 0d0], [4d0, 4d0, 6d0], 5, 0.3d0, 0.2d0, 1d0, &
            3_c_int64_t, stat=st, errmsg=msg)
        call expect_err(st, GRAN_ERR_INVALID, msg, 'rmax', 'rmax < rmin rejected')

        call gran_remove_particles(sys, [4_c_int64_t, 1_c_int64_t])
        call gran_get_ids(sys, left)
        call expect(all(left == pack(ids, ids /= 4 .and. ids /= 1)), 'removal keeps ids')
        msg = ''
        call gran_remove_particles(sys, [0_c_int64_t, 0_c_int64_t], stat=st, errmsg=msg)
        call expect_err(st, GRAN_ERR_INVALID, msg, 'id 0', 'duplicate id rejected')
        msg = ''
        call gran_remove_particles(sys, [1_c_int64_t], stat=st, errmsg=msg)
        call expect_err(st, GRAN_ERR_RANGE, msg, 'id 1', 'removed id rejected')
        call gran_remove_in_region(sys, [0d0, 0d0, 0d0], [4d0, 4d0, 0.5d0], removed)
        call expect(removed == 0 .and. gran_count(sys) == 28, 'remove_in_region: none below floor')

        types(1:28) = int(mod([(k, k = 1, 28)], 2), c_int32_t)
        call gran_set_types(sys, types(1:28))
        got = -1
        call gran_get_types(sys, got)
        call expect(all(got(1:28) == types(1:28)) .and. all(got(29:30) == -1), 'set/get types')
        call gran_set_frozen_type(sys, 1, .true.)
        msg = ''
        call gran_set_frozen_type(sys, 9, .true., stat=st, errmsg=msg)
        call expect_err(st, GRAN_ERR_RANGE, msg, 'type 9', 'unknown type rejected')
        call gran_set_gravity(sys, [0d0, 0d0, -2d0])
        call gran_get_positions(sys, x0)
        call gran_step(sys, 100)
        call gran_get_velocities(sys, v)
        call gran_get_positions(sys, x1)
        ok = .true.
        do k = 1, 28
            if (types(k) == 1) then
                ok = ok .and. all(x1(:, k) == x0(:, k)) .and. all(v(:, k) == 0)
            end if
        end do
        call expect(ok, 'frozen type stays put')
        ! falling 1e-4 in 100 steps, none has reached another sphere or the floor
        call expect(gran_contact_count(sys) == 0 .and. &
            all(pack(abs(v(3, :) + 2d0 * 100 * 1d-4), types(1:28) == 0) < 1d-15), &
            'free fall v = g t')
        call gran_remove_in_region(sys, [0d0, 0d0, 0d0], [4d0, 4d0, 3d0], removed)
        call expect(removed == count(x1(3, :) < 3) .and. gran_count(sys) == 28 - removed, &
            'remove_in_region count')
        call gran_destroy(sys)
    end subroutine test_insert_remove_types

    !> A held force and torque on a free sphere, then the same by the callback: v = F t / m,
    !> w = T t / I, exact for constant forces in velocity Verlet (1e-14: rounding). The
    !> callback runs after the setup evaluation and once per step.
    subroutine test_external_and_callback()
        real(c_double), parameter :: dt = 1d-3, f = 0.4d0, inertia = 0.4d0 * mass * r0**2
        type(gran_system_t) :: sys
        integer(c_int), target :: state(2)
        real(c_double) :: v(3, 1), w(3, 1), v_before(3, 1)
        integer :: st
        character(len=300) :: msg
        call gran_create(sys)
        call gran_set_box(sys, [0d0, 0d0, 0d0], [10d0, 10d0, 10d0], [.false., .false., .false.])
        call gran_set_timestep(sys, dt)
        call gran_set_pair_style(sys, GRAN_HOOKE, 1d4, 10d0, 0.5d0, 1)
        call gran_add_particles(sys, reshape([5d0, 5d0, 5d0], [3, 1]), [r0], [1d0])
        call gran_set_external(sys, torque=reshape([0d0, 0d0, f], [3, 1]))
        call gran_step(sys, 100)
        call gran_get_omegas(sys, w)
        call gran_get_velocities(sys, v)
        call expect(abs(w(3, 1) - f * 100 * dt / inertia) < 1d-14 .and. all(v == 0), &
            'external torque: w = T t / I')
        call gran_clear_external(sys)
        call gran_step(sys, 10)
        call gran_get_omegas(sys, v_before)
        call expect(all(v_before == w), 'cleared: nothing acts')
        msg = ''
        call gran_add_forces(sys, reshape([f, 0d0, 0d0], [3, 1]), stat=st, errmsg=msg)
        call expect_err(st, GRAN_ERR_STATE, msg, 'callback', 'add_forces outside the callback')

        state = [0, 0] ! calls so far, the call that stops (0: never)
        call gran_set_post_force_callback(sys, push_callback, c_loc(state))
        call gran_get_velocities(sys, v_before)
        call gran_step(sys, 10)
        call expect(state(1) == 11, 'callback: setup + once per step')
        call gran_step(sys, 5)
        call expect(state(1) == 16, 'callback: no setup without a change')
        call gran_get_velocities(sys, v)
        call expect(abs(v(1, 1) - v_before(1, 1) - f * 15 * dt / mass) < 1d-14, &
            'callback add_forces: v = F t / m')
        state = [0, 3]
        call gran_set_timestep(sys, dt) ! a change: the next step begins with a setup
        msg = ''
        call gran_step(sys, 10, stat=st, errmsg=msg)
        call expect_err(st, GRAN_ERR_CALLBACK, msg, 'callback', 'callback stops step')
        call expect(gran_current_step(sys) == 127, 'stopped after the step it was called in')
        call gran_set_post_force_callback(sys)
        call gran_step(sys, 2)
        call expect(state(1) == 3 .and. gran_current_step(sys) == 129, 'callback removed')
        call gran_destroy(sys)
    end subroutine test_external_and_callback

    !> A pressed pair at rest (see make_pressed_pair): contacts and external forces sum to
    !> the particle forces; the stress is the contact virial P_xx = d0 F / V; a shear set
    !> on the pair gives the next step's spring force -kt s', s' = s (1 - 7 kt dt^2/(2 m))
    !> (both spheres respond; 1e-6).
    subroutine test_contacts_and_stress()
        real(c_double), parameter :: kn = 1d4, kt = 2 * kn / 7, dt = 1d-4, s0 = 1d-4
        type(gran_system_t) :: sys
        type(gran_contact_t), allocatable :: cs(:)
        real(c_double) :: p(6), f(3, 2), t(3, 2), h01(3), h10(3), s1, fx
        integer :: st
        character(len=300) :: msg
        call make_pressed_pair(sys, GRAN_HOOKE_HISTORY)
        msg = ''
        call gran_get_contacts(sys, cs, stat=st, errmsg=msg)
        call expect_err(st, GRAN_ERR_STATE, msg, 'tracking', 'contacts need tracking')
        call expect(size(cs) == 0, 'failed get_contacts: none')
        msg = ''
        call gran_get_stress(sys, p, stat=st, errmsg=msg)
        call expect_err(st, GRAN_ERR_STATE, msg, 'tracking', 'stress needs tracking')
        call gran_track_contacts(sys, .true.)
        call gran_step(sys, 1)
        fx = kn * (2 * r0 - d0)
        call gran_get_stress(sys, p)
        call expect(abs(p(1) / (d0 * fx / 64) - 1) < 1d-12 .and. all(abs(p(2:6)) < 1d-12), &
            'stress of a pressed pair: P_xx = d F / V')
        call gran_set_contact_history(sys, 0_c_int64_t, 1_c_int64_t, [0d0, s0, 0d0])
        call gran_step(sys, 1)
        call gran_get_contacts(sys, cs)
        call gran_get_forces(sys, f)
        call gran_get_torques(sys, t)
        call expect(size(cs) == 1 .and. cs(1)%kind == GRAN_CONTACT_PARTICLE .and. &
            cs(1)%i == 0 .and. cs(1)%j == 1, 'one pair contact')
        call expect(all(abs(f(:, 1) - (cs(1)%force + [fx, 0d0, 0d0])) < 1d-12 * fx) .and. &
            all(abs(f(:, 2) - (-cs(1)%force - [fx, 0d0, 0d0])) < 1d-12 * fx) .and. &
            all(t(:, 1) == cs(1)%torque_i) .and. all(t(:, 2) == cs(1)%torque_j), &
            'contact and external forces sum to the particle forces')
        s1 = s0 * (1 - 7 * kt * dt**2 / (2 * mass))
        call gran_get_contact_history(sys, 0_c_int64_t, 1_c_int64_t, h01)
        call gran_get_contact_history(sys, 1_c_int64_t, 0_c_int64_t, h10)
        call expect(abs(cs(1)%tangential_elastic(2) / (-kt * s1) - 1) < 1d-6 .and. &
            all(h01 == cs(1)%shear) .and. all(h10 == -h01), 'pair history: -kt s'', antisymmetric')
        msg = ''
        call gran_set_contact_history(sys, 0_c_int64_t, 0_c_int64_t, [0d0, 0d0, 0d0], st, msg)
        call expect_err(st, GRAN_ERR_INVALID, msg, 'i = j', 'history of i with itself')
        call gran_destroy(sys)
        call make_pressed_pair(sys, GRAN_HOOKE)
        msg = ''
        call gran_set_contact_history(sys, 0_c_int64_t, 1_c_int64_t, [0d0, s0, 0d0], st, msg)
        call expect_err(st, GRAN_ERR_STATE, msg, 'history', 'gran/hooke keeps no history')
        call gran_destroy(sys)
    end subroutine test_contacts_and_stress

    !> A sphere set sliding at v0 without spin on a rough floor ends rolling at 5/7 v0,
    !> having lost 2/7 of its kinetic energy: the budget books all of it as dissipation
    !> and balances (1e-9: measured 2e-13).
    subroutine test_energy_budget()
        real(c_double), parameter :: v0 = 1
        type(gran_system_t) :: sys
        type(gran_energy_t) :: e
        type(gran_profile_t) :: p
        real(c_double) :: v(3, 1), ke0, lost
        integer :: st
        character(len=300) :: msg
        call make_floor(sys, 1d0, 0.3d0)
        call gran_step(sys, 2000)
        msg = ''
        call gran_get_energy_budget(sys, e, stat=st, errmsg=msg)
        call expect_err(st, GRAN_ERR_STATE, msg, 'tracking', 'budget needs tracking')
        call gran_track_contacts(sys, .true.)
        call gran_set_velocities(sys, reshape([v0, 0d0, 0d0], [3, 1]))
        call gran_step(sys, 20000)
        call gran_get_velocities(sys, v)
        call gran_get_energy_budget(sys, e)
        ke0 = 0.5d0 * mass * v0**2
        lost = e%dissipated_normal + e%dissipated_tangential + e%dissipated_sliding + &
            e%dissipated_numerical
        call expect(abs(v(1, 1) - 5 * v0 / 7) < 1d-9, 'sliding sphere ends at 5/7 v0')
        call expect(abs(lost / (2 * ke0 / 7) - 1) < 1d-9 .and. &
            abs(e%balance_error) < 1d-10 * ke0, 'energy budget: 2/7 lost, balanced')
        call gran_get_profile(sys, p)
        call expect(p%steps == 22000 .and. p%neighbor_builds >= 2 .and. p%pair_seconds >= 0, &
            'profile counts the steps and builds')
        call gran_reset_profile(sys)
        call gran_get_profile(sys, p)
        call expect(p%steps == 0 .and. p%pair_seconds == 0, 'profile starts again from zero')
        call gran_destroy(sys)
    end subroutine test_energy_budget

    !> A sphere sliding on the floor, saved mid-slide (wall shear history and all) to a file
    !> and to a buffer: both loaded copies go on bitwise as the original (the reference is
    !> the run never saved). Failed loads leave the handle null and say why.
    subroutine test_checkpoints()
        character(len=*), parameter :: path = 'test_gran_checkpoint.gran'
        type(gran_system_t) :: sys, from_file, from_buffer, bad
        integer(c_int8_t), allocatable :: bytes(:), again(:)
        real(c_double) :: x(3, 1, 3), v(3, 1, 3), w(3, 1, 3), shear(3, 3)
        integer :: st, k, u
        character(len=300) :: msg
        call make_floor(sys, 1d0, 0.3d0)
        call gran_step(sys, 2000)
        call gran_set_velocities(sys, reshape([1d0, 0d0, 0d0], [3, 1]))
        call gran_step(sys, 500)
        call gran_save(sys, path)
        call gran_load(from_file, path)
        call gran_save_buffer(sys, bytes)
        call expect(size(bytes) > 0 .and. all(bytes(1:8) == transfer('GRANSAVE', bytes(1:8))), &
            'checkpoint buffer starts with GRANSAVE')
        call gran_load_buffer(from_buffer, bytes)
        call gran_step(sys, 1000)
        call gran_step(from_file, 1000)
        call gran_step(from_buffer, 1000)
        call gran_get_positions(sys, x(:, :, 1))
        call gran_get_positions(from_file, x(:, :, 2))
        call gran_get_positions(from_buffer, x(:, :, 3))
        call gran_get_velocities(sys, v(:, :, 1))
        call gran_get_velocities(from_file, v(:, :, 2))
        call gran_get_velocities(from_buffer, v(:, :, 3))
        call gran_get_omegas(sys, w(:, :, 1))
        call gran_get_omegas(from_file, w(:, :, 2))
        call gran_get_omegas(from_buffer, w(:, :, 3))
        call gran_get_wall_contact_history(sys, 0_c_int64_t, 0, shear(:, 1))
        call gran_get_wall_contact_history(from_file, 0_c_int64_t, 0, shear(:, 2))
        call gran_get_wall_contact_history(from_buffer, 0_c_int64_t, 0, shear(:, 3))
        call expect(any(shear(:, 1) /= 0), 'checkpoint: the wall contact keeps history')
        do k = 2, 3
            call expect(all(x(:, :, k) == x(:, :, 1)) .and. all(v(:, :, k) == v(:, :, 1)) .and. &
                all(w(:, :, k) == w(:, :, 1)) .and. all(shear(:, k) == shear(:, 1)) .and. &
                gran_current_step(from_file) == gran_current_step(sys), &
                'checkpoint: loaded copy continues bitwise')
        end do
        call gran_save_buffer(from_file, again)
        call gran_save_buffer(sys, bytes)
        call expect(size(again) == size(bytes) .and. all(again == bytes), &
            'checkpoint: loaded copy saves the same bytes')

        msg = ''
        call gran_load_buffer(bad, bytes(1:size(bytes) - 1), stat=st, errmsg=msg)
        call expect_err(st, GRAN_ERR_FORMAT, msg, 'truncated', 'load_buffer: truncated')
        call expect(.not. gran_associated(bad), 'failed load leaves the handle null')
        msg = ''
        call gran_load_buffer(bad, transfer('not a checkpoint, just text', bytes), stat=st, &
            errmsg=msg)
        call expect_err(st, GRAN_ERR_FORMAT, msg, 'not a libgran checkpoint', 'load_buffer: text')
        msg = ''
        call gran_load(bad, 'no_such_dir/none.gran', stat=st, errmsg=msg)
        call expect_err(st, GRAN_ERR_IO, msg, 'no_such_dir/none.gran', 'load: missing file')
        call expect(.not. gran_associated(bad), 'failed load leaves the handle null')
        msg = ''
        call gran_save(sys, 'no_such_dir/none.gran', stat=st, errmsg=msg)
        call expect_err(st, GRAN_ERR_IO, msg, 'no_such_dir/none.gran', 'save: missing directory')
        open (newunit=u, file=path, status='old')
        close (u, status='delete')
        call gran_destroy(sys)
        call gran_destroy(from_file)
        call gran_destroy(from_buffer)
    end subroutine test_checkpoints

    ! ---- input and output, progress ----------------------------------------------------

    !> Three spheres of a LAMMPS data file, their lines out of id order (7, 3, 5), with
    !> velocities; line 11 is the first atom.
    subroutine data_lines(lines)
        character(len=40), intent(out) :: lines(19)
        lines = [character(len=40) :: 'LAMMPS data file: three spheres', '', '3 atoms', &
            '2 atom types', '0 4 xlo xhi', '0 4 ylo yhi', '0 6 zlo zhi', '', 'Atoms # sphere', &
            '', '7 2 1.0 1.5 1 1 1', '3 1 0.8 2.0 3 1 1', '5 1 1.0 1.0 1 3 2', '', &
            'Velocities', '', '3 0.1 0 0 0 0 0', '5 0 0.2 0 0 0 0', '7 0 0 -0.3 0 0 0.5']
    end subroutine data_lines

    subroutine write_lines(path, lines)
        character(len=*), intent(in) :: path, lines(:)
        integer :: u, k
        open (newunit=u, file=path, status='replace', action='write')
        do k = 1, size(lines)
            write (u, '(a)') trim(lines(k))
        end do
        close (u)
    end subroutine write_lines

    subroutine delete_file(path)
        character(len=*), intent(in) :: path
        integer :: u
        open (newunit=u, file=path, status='old')
        close (u, status='delete')
    end subroutine delete_file

    !> The first line of a file ('' if it cannot be read).
    function first_line(path) result(line)
        character(len=*), intent(in) :: path
        character(len=80) :: line
        integer :: u, ios
        line = ''
        open (newunit=u, file=path, status='old', action='read', iostat=ios)
        if (ios /= 0) return
        read (u, '(a)', iostat=ios) line
        close (u)
    end function first_line

    !> A system read from data_lines, then a fourth sphere added that has no LAMMPS id.
    subroutine make_read(sys)
        type(gran_system_t), intent(out) :: sys
        character(len=40) :: lines(19)
        integer :: added
        call data_lines(lines)
        call write_lines('test_gran_three.data', lines)
        call gran_create(sys)
        call gran_read_lammps_data(sys, 'test_gran_three.data', added)
        call delete_file('test_gran_three.data')
        call expect(added == 3, 'read_lammps_data: 3 added')
        call gran_add_particles(sys, reshape([3d0, 3d0, 4d0], [3, 1]), [r0], [1d0])
        call gran_set_timestep(sys, 1d-3)
        call gran_set_pair_style(sys, GRAN_HOOKE, 1d4, 10d0, 0.5d0, 1)
    end subroutine make_read

    !> Added in ascending LAMMPS id order (3, 5, 7) with their types, positions and
    !> velocities as written, radius d/2 and mass density pi/6 d^3 (1e-15: LAMMPS's order
    !> of the product may round the last bit differently); the fourth sphere has LAMMPS id
    !> -1. A malformed file gives GRAN_ERR_FORMAT with its line and adds nothing.
    subroutine test_lammps_data()
        real(c_double), parameter :: pi = acos(-1d0)
        type(gran_system_t) :: sys
        character(len=40) :: lines(19)
        integer(c_int64_t) :: lids(4), id
        integer(c_int32_t) :: types(4)
        real(c_double) :: x(3, 4), v(3, 4), w(3, 4), rad(4), m(4)
        integer :: st, added
        character(len=300) :: msg
        call make_read(sys)
        call gran_get_lammps_ids(sys, lids)
        call gran_get_types(sys, types)
        call expect(gran_count(sys) == 4 .and. all(lids == [3, 5, 7, -1]) .and. &
            all(types == [1, 1, 2, 0]), 'read_lammps_data: LAMMPS ids and types in id order')
        call gran_find_lammps_id(sys, 7_c_int64_t, id)
        call expect(id == 2, 'find_lammps_id(7) = 2')
        msg = ''
        call gran_find_lammps_id(sys, 4_c_int64_t, id, stat=st, errmsg=msg)
        call expect_err(st, GRAN_ERR_RANGE, msg, 'lammps_id = 4', 'find_lammps_id: not held')
        call expect(id == -1, 'find_lammps_id: -1 when not found')
        call gran_get_positions(sys, x)
        call gran_get_velocities(sys, v)
        call gran_get_omegas(sys, w)
        call gran_get_radii(sys, rad)
        call gran_get_masses(sys, m)
        call expect(all(x(:, 1:3) == reshape([3d0, 1d0, 1d0, 1d0, 3d0, 2d0, 1d0, 1d0, 1d0], &
            [3, 3])), 'read_lammps_data: positions')
        call expect(all(v(:, 1:3) == reshape([0.1d0, 0d0, 0d0, 0d0, 0.2d0, 0d0, 0d0, 0d0, &
            -0.3d0], [3, 3])) .and. all(w(:, 1:2) == 0) .and. all(w(:, 3) == [0d0, 0d0, 0.5d0]), &
            'read_lammps_data: velocities')
        call expect(all(rad == [0.4d0, 0.5d0, 0.5d0, r0]) .and. &
            all(abs(m(1:3) / ([2d0 * 0.8d0**3, 1d0, 1.5d0] * pi / 6) - 1) < 1d-15), &
            'read_lammps_data: radius d/2, mass density pi/6 d^3')
        call gran_destroy(sys)

        call data_lines(lines)
        lines(13) = '5 1 0 1.0 1 3 2'
        call write_lines('test_gran_bad.data', lines)
        call gran_create(sys)
        msg = ''
        added = -1
        call gran_read_lammps_data(sys, 'test_gran_bad.data', added, stat=st, errmsg=msg)
        call expect_err(st, GRAN_ERR_FORMAT, msg, 'line 13: diameter', &
            'read_lammps_data: malformed line')
        call expect(added == 0 .and. gran_count(sys) == 0, 'malformed file: nothing added')
        call delete_file('test_gran_bad.data')
        msg = ''
        call gran_read_lammps_data(sys, 'no_such_dir/none.data', stat=st, errmsg=msg)
        call expect_err(st, GRAN_ERR_IO, msg, 'no_such_dir/none.data', 'read_lammps_data: missing')
        call gran_destroy(sys)
    end subroutine test_lammps_data

    !> A dump frame holds the getters' numbers to the bit (%.17g reads back exactly), ids
    !> the LAMMPS ids and libgran id + 1 (4) for the added sphere; appending adds a frame.
    !> The VTK files are XML.
    subroutine test_dump_and_vtk()
        character(len=*), parameter :: dump = 'test_gran.dump', vtk = 'test_gran.vtp', &
            walls = 'test_gran_walls.vtp'
        type(gran_system_t) :: sys
        real(c_double) :: x(3, 4), v(3, 4), w(3, 4), f(3, 4), rad(4), bounds(2, 3), vals(13)
        integer(c_int64_t) :: step, lid(4)
        integer :: u, k, n, typ, st, frames, ios
        character(len=300) :: line, msg
        call make_read(sys)
        call gran_set_gravity(sys, [0d0, 0d0, -1d0])
        call gran_step(sys, 2)
        call gran_write_lammps_dump(sys, dump)
        call gran_get_positions(sys, x)
        call gran_get_velocities(sys, v)
        call gran_get_omegas(sys, w)
        call gran_get_forces(sys, f)
        call gran_get_radii(sys, rad)
        open (newunit=u, file=dump, status='old', action='read')
        read (u, '(a)') line
        call expect(line == 'ITEM: TIMESTEP', 'dump: ITEM: TIMESTEP')
        read (u, *) step
        read (u, '(a)') line
        read (u, *) n
        call expect(step == 2 .and. line == 'ITEM: NUMBER OF ATOMS' .and. n == 4, &
            'dump: step 2, 4 atoms')
        read (u, '(a)') line
        read (u, *) bounds
        call expect(line == 'ITEM: BOX BOUNDS ff ff ff' .and. all(bounds == reshape([0d0, 4d0, &
            0d0, 4d0, 0d0, 6d0], [2, 3])), 'dump: box bounds')
        read (u, '(a)') line
        call expect(line == 'ITEM: ATOMS id type radius x y z vx vy vz omegax omegay omegaz ' &
            //'fx fy fz', 'dump: columns')
        read (u, *) lid(1), typ, vals
        call expect(lid(1) == 3 .and. typ == 1 .and. all(vals == [rad(1), x(:, 1), v(:, 1), &
            w(:, 1), f(:, 1)]) .and. f(3, 1) < 0, 'dump: first line, bit for bit')
        do k = 2, 4
            read (u, *) lid(k)
        end do
        call expect(all(lid == [3, 5, 7, 4]), 'dump: LAMMPS ids, then libgran id + 1')
        close (u)
        call gran_step(sys, 1)
        call gran_write_lammps_dump(sys, dump, append=.true.)
        frames = 0
        open (newunit=u, file=dump, status='old', action='read')
        do
            read (u, '(a)', iostat=ios) line
            if (ios /= 0) exit
            if (line == 'ITEM: TIMESTEP') frames = frames + 1
        end do
        close (u, status='delete')
        call expect(frames == 2, 'dump: append adds a frame')
        msg = ''
        call gran_write_lammps_dump(sys, 'no_such_dir/run.dump', stat=st, errmsg=msg)
        call expect_err(st, GRAN_ERR_IO, msg, 'no_such_dir/run.dump', 'dump: missing directory')

        call gran_write_vtk(sys, vtk)
        call expect(first_line(vtk) == '<?xml version="1.0"?>', 'write_vtk: an XML file')
        call delete_file(vtk)
        call gran_add_wall_plane(sys, 2, 0d0, 1)
        call gran_write_vtk_walls(sys, walls, [0d0, 0d0, 0d0], [4d0, 4d0, 6d0])
        call expect(first_line(walls) == '<?xml version="1.0"?>', 'write_vtk_walls: an XML file')
        call delete_file(walls)
        msg = ''
        call gran_write_vtk_walls(sys, walls, [0d0, 0d0, 0d0], [4d0, 0d0, 6d0], st, msg)
        call expect_err(st, GRAN_ERR_INVALID, msg, 'hi[1]', 'write_vtk_walls: hi <= lo')
        msg = ''
        call gran_write_vtk_walls(sys, walls, [0d0, 0d0], [4d0, 4d0, 6d0], st, msg)
        call expect_err(st, GRAN_ERR_INVALID, msg, 'lo', 'write_vtk_walls: lo of 2')
        call gran_destroy(sys)
    end subroutine test_dump_and_vtk

    !> Two spheres 0.002 apart closing at 2 (in contact from step 6): reported after steps
    !> 10, 20, 30 and the call's last (35), then 40 and 42 (the next call's last); the last
    !> report is the state the call leaves; time = step dt (1e-15: 42 rounded additions
    !> of dt); the run is bitwise the one without a callback. A nonzero return stops
    !> gran_step after the step reported.
    subroutine test_progress()
        real(c_double), parameter :: dt = 2d-4
        type(gran_system_t) :: sys, plain
        type(progress_log_t), target :: log
        type(gran_progress_t) :: last
        real(c_double) :: x(3, 2), y(3, 2), ket, ker
        integer :: st, k
        character(len=300) :: msg
        call make_closing_pair(sys)
        call make_closing_pair(plain)
        log%calls = 0
        log%stop_at = 0
        msg = ''
        call gran_set_progress_callback(sys, progress_callback, 0, c_loc(log), st, msg)
        call expect_err(st, GRAN_ERR_INVALID, msg, 'every', 'progress: every = 0')
        call gran_set_progress_callback(sys, progress_callback, 10, c_loc(log))
        call gran_step(sys, 35)
        call gran_step(sys, 7)
        call gran_step(plain, 42)
        call expect(log%calls == 6, 'progress: 6 reports')
        call expect(all(log%reports(1:6)%step == [10, 20, 30, 35, 40, 42]) .and. &
            all(log%reports(1:6)%call_step == [10, 20, 30, 35, 5, 7]) .and. &
            all(log%reports(1:6)%call_steps == [35, 35, 35, 35, 7, 7]), &
            'progress: after every 10th step and each call''s last')
        call expect(all([(abs(log%reports(k)%time - log%reports(k)%step * dt) < 1d-15, &
            k = 1, 6)]) .and. all(log%reports(1:6)%particle_steps_per_second >= 0), &
            'progress: time = step dt, speed >= 0')
        last = log%reports(6)
        call gran_get_energy(sys, ket, ker)
        call expect(last%time == gran_current_time(sys) .and. last%kinetic == ket + ker .and. &
            last%contacts == 1 .and. gran_contact_count(sys) == 1, &
            'progress: the last report is the final state')
        call gran_get_positions(sys, x)
        call gran_get_positions(plain, y)
        call expect(all(x == y), 'progress: the run is unchanged')
        log%stop_at = log%calls + 2
        msg = ''
        call gran_step(sys, 100, stat=st, errmsg=msg)
        call expect_err(st, GRAN_ERR_CALLBACK, msg, 'progress callback', 'progress: stops step')
        call expect(gran_current_step(sys) == 60, 'progress: stopped after the step reported')
        call gran_set_progress_callback(sys)
        call gran_step(sys, 10)
        call expect(log%calls == 8, 'progress: removed')
        call gran_destroy(sys)
        call gran_destroy(plain)
    end subroutine test_progress

    subroutine make_closing_pair(sys)
        type(gran_system_t), intent(out) :: sys
        call gran_create(sys)
        call gran_set_box(sys, [-5d0, -5d0, -5d0], [5d0, 5d0, 5d0], [.false., .false., .false.])
        call gran_set_timestep(sys, 2d-4)
        call gran_set_pair_style(sys, GRAN_HOOKE, 1d4, 20d0, 0d0, 1)
        call gran_add_particles(sys, reshape([-0.501d0, 0d0, 0d0, 0.501d0, 0d0, 0d0], [3, 2]), &
            [r0, r0], [1d0, 1d0], v=reshape([1d0, 0d0, 0d0, -1d0, 0d0, 0d0], [3, 2]))
    end subroutine make_closing_pair

end program test_gran

!> The post-force callback of test_external_and_callback: user points to integer(c_int)
!> state(2), the number of calls so far and the call that asks to stop (0: none). Pushes
!> the one particle along x with 0.4.
function push_callback(sys, user) bind(c) result(r)
    use, intrinsic :: iso_c_binding
    use gran
    implicit none
    type(c_ptr), value :: sys, user
    integer(c_int) :: r
    integer(c_int), pointer :: state(:)
    integer :: st
    call c_f_pointer(user, state, [2])
    state(1) = state(1) + 1
    call gran_add_forces(gran_callback_system(sys), reshape([0.4d0, 0d0, 0d0], [3, 1]), stat=st)
    r = merge(1_c_int, 0_c_int, st /= GRAN_OK .or. state(1) == state(2))
end function push_callback

!> The progress callback of test_progress: user points to a progress_log_t; records the
!> report, and asks to stop at report stop_at.
function progress_callback(progress, user) bind(c) result(r)
    use, intrinsic :: iso_c_binding
    use gran
    implicit none
    type(gran_progress_t), intent(in) :: progress
    type(c_ptr), value :: user
    integer(c_int) :: r
    type, bind(c) :: progress_log_t ! as in the program
        integer(c_int) :: calls, stop_at
        type(gran_progress_t) :: reports(8)
    end type progress_log_t
    type(progress_log_t), pointer :: log
    call c_f_pointer(user, log)
    log%calls = log%calls + 1
    if (log%calls <= size(log%reports)) log%reports(log%calls) = progress
    r = merge(1_c_int, 0_c_int, log%calls == log%stop_at)
end function progress_callback
