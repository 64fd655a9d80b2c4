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

end program test_gran
