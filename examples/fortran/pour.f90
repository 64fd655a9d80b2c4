! pour.f90: the Fortran twin of examples/c/pour.c. Pour 2880 grains onto a frozen rough
! bed of 900 spheres and let them settle; the same system, random numbers, particle order,
! parameters and steps as the C example, so the final state matches it bit for bit.
!
!   make -f Makefile -f bindings/fortran/Makefile.inc fortran-demo
!   build/examples/pour_fortran [FILE]
!
! With FILE, the final state is written there: one line per particle in id order,
! "x y z vx vy vz", each formatted as C's "%.17g", separated by one space.
! Reduced units: grain diameter about 1, density 1, gravity 1.
! The thermo table is printed by the progress callback, which keeps the latest and the
! largest kinetic energy in the record it is given.
module pour_thermo
    use, intrinsic :: iso_c_binding
    use, intrinsic :: iso_fortran_env, only: output_unit
    use gran
    implicit none
    type, bind(c) :: thermo_t
        real(c_double) :: kinetic, peak
    end type thermo_t
contains
    function print_row(progress, user) bind(c) result(r)
        type(gran_progress_t), intent(in) :: progress
        type(c_ptr), value :: user
        integer(c_int) :: r
        type(thermo_t), pointer :: t
        call c_f_pointer(user, t)
        t%kinetic = progress%kinetic
        t%peak = max(t%peak, progress%kinetic)
        write (*, '(i8,1x,f8.2,1x,es15.6,1x,i9,1x,es17.3,1x,f5.1,a)') progress%step, &
            progress%time, progress%kinetic, progress%contacts, &
            progress%particle_steps_per_second, &
            100 * real(progress%call_step, c_double) / real(progress%call_steps, c_double), '%'
        flush (output_unit)
        r = 0
    end function print_row
end module pour_thermo

program pour
    use, intrinsic :: iso_c_binding
    use gran
    use pour_thermo
    implicit none

    integer, parameter :: dp = c_double, i8 = c_int64_t
    real(dp), parameter :: pi = 3.14159265358979323846_dp
    integer, parameter :: BED = 30, SIDE = 24, LAYERS = 5, ROWS = 20
    integer, parameter :: NBED = BED * BED, NGRAIN = SIDE * SIDE * LAYERS
    integer, parameter :: NTOTAL = NBED + NGRAIN
    ! contact law (LAMMPS: pair_style gran/hooke/history 2000 NULL 50 NULL 0.5 1)
    real(dp), parameter :: kn = 2000, gamma_n = 50, xmu = 0.5_dp
    integer, parameter :: dampflag = 1
    real(dp), parameter :: dt = 5e-4_dp, t_end = 16, skin = 0.1_dp, L = 30
    real(dp), parameter :: spacing = L / SIDE, z0 = 1.5_dp
    ! splitmix64 constants, assembled from 32-bit halves (Fortran has no unsigned type)
    integer(i8), parameter :: M16 = int(z'FFFF', i8), M32 = int(z'FFFFFFFF', i8)
    integer(i8), parameter :: GOLDEN = ior(ishft(int(z'9E3779B9', i8), 32), int(z'7F4A7C15', i8))
    integer(i8), parameter :: MIX1 = ior(ishft(int(z'BF58476D', i8), 32), int(z'1CE4E5B9', i8))
    integer(i8), parameter :: MIX2 = ior(ishft(int(z'94D049BB', i8), 32), int(z'133111EB', i8))

    type(gran_system_t) :: sys
    real(dp), allocatable :: x(:, :), v(:, :), radius(:), density(:)
    integer(i8), allocatable :: ids(:)
    integer(i8) :: rng, chunk, t0, t1, rate
    real(dp) :: meff, t_c, ke, ke_peak, busy, ztop
    integer :: i, j, k, a, n, b, g, u
    type(thermo_t), target :: thermo
    character(len=256) :: fname

    meff = 0.5_dp * (4.0_dp / 3.0_dp * pi * 0.45_dp * 0.45_dp * 0.45_dp)
    t_c = pi / sqrt(kn / meff - 0.25_dp * gamma_n * gamma_n)
    chunk = int(t_end / dt + 0.5_dp, i8) / ROWS

    allocate (x(3, NTOTAL), v(3, NTOTAL), radius(NTOTAL), density(NTOTAL), ids(NTOTAL))
    rng = 2024
    n = 0
    ! the bed: a jittered square lattice of spheres around z = 0
    do i = 0, BED - 1
        do j = 0, BED - 1
            n = n + 1
            x(1, n) = (i + 0.5_dp) * (L / BED) + uniform(rng, -0.1_dp, 0.1_dp)
            x(2, n) = (j + 0.5_dp) * (L / BED) + uniform(rng, -0.1_dp, 0.1_dp)
            x(3, n) = uniform(rng, -0.15_dp, 0.15_dp)
            v(:, n) = 0
            radius(n) = 0.5_dp
            density(n) = 1
        end do
    end do
    ! the grains: radius 0.45-0.55, on a loose lattice above the bed, small velocities
    do k = 0, LAYERS - 1
        do i = 0, SIDE - 1
            do j = 0, SIDE - 1
                n = n + 1
                x(1, n) = (i + 0.5_dp) * spacing
                x(2, n) = (j + 0.5_dp) * spacing
                x(3, n) = z0 + k * spacing
                do a = 1, 3
                    v(a, n) = uniform(rng, -0.1_dp, 0.1_dp)
                end do
                radius(n) = uniform(rng, 0.45_dp, 0.55_dp)
                density(n) = 1
            end do
        end do
    end do

    ! without stat, any failure stops with "libgran: <function>: <message>"
    call gran_create(sys)
    call gran_set_box(sys, [0.0_dp, 0.0_dp, -1.0_dp], [L, L, z0 + LAYERS * spacing + 1.0_dp], &
        [.true., .true., .false.])
    call gran_set_timestep(sys, dt)
    call gran_set_skin(sys, skin)
    call gran_set_gravity(sys, [0.0_dp, 0.0_dp, -1.0_dp])
    call gran_set_pair_style(sys, GRAN_HOOKE_HISTORY, kn, gamma_n, xmu, dampflag)
    call gran_add_particles(sys, x, radius, density, v=v, ids=ids)
    do b = 1, NBED
        call gran_set_frozen(sys, ids(b), .true.)
    end do

    write (*, '(3a,i0,a,i0,a)') 'libgran ', gran_version_string(), ', gran/hooke/history: ', &
        NGRAIN, ' grains poured onto ', NBED, ' frozen bed spheres'
    write (*, '(a,es9.3,a,i0,a,es9.3,a,i0,a)') 'dt = ', dt, ' = t_c/', nint(t_c / dt), &
        ' (shortest contact time t_c = ', t_c, '), ', ROWS * chunk, ' steps'
    write (*, '(a,i0,a)') 'particle-steps/s counts all ', NTOTAL, ' particles, frozen ones included'
    write (*, '(/,a8,1x,a8,1x,a15,1x,a9,1x,a17,1x,a6)') 'step', 'time', 'kinetic energy', &
        'contacts', 'particle-steps/s', 'done'

    ! one call for the whole run; the progress callback prints a thermo row every chunk
    thermo = thermo_t(0, 0)
    call gran_set_progress_callback(sys, print_row, int(chunk), c_loc(thermo))
    call system_clock(t0, rate)
    call gran_step(sys, ROWS * chunk)
    call system_clock(t1)
    busy = real(t1 - t0, dp) / real(rate, dp)
    ke = thermo%kinetic
    ke_peak = thermo%peak

    ! read the positions back: the height of the settled pile
    call gran_get_positions(sys, x)
    call gran_get_velocities(sys, v)
    ztop = 0
    do g = NBED + 1, NTOTAL
        if (x(3, g) + radius(g) > ztop) ztop = x(3, g) + radius(g)
    end do
    write (*, '(/,a,es9.3,a,es8.1,a,i0,a,f0.2,a,es9.3,a)') 'settled: kinetic energy ', ke, &
        ' (', ke / ke_peak, ' of its peak), ', gran_contact_count(sys), ' contacts, pile height ', &
        ztop, ', ', NTOTAL * real(ROWS * chunk, dp) / busy, ' particle-steps/s'

    if (command_argument_count() >= 1) then
        call get_command_argument(1, fname)
        open (newunit=u, file=trim(fname), status='replace', action='write')
        do g = 1, NTOTAL
            write (u, '(6es25.16e3)') x(:, g), v(:, g) ! 17 significant digits round-trip
        end do
        close (u)
    end if
    call gran_destroy(sys)

contains

    ! ---- splitmix64 with unsigned 64-bit semantics on signed integers ------------------
    ! Only bit operations and products below 2^48 are used, so nothing overflows.

    pure function add64(p, q) result(s) ! p + q mod 2^64
        integer(i8), intent(in) :: p, q
        integer(i8) :: s, lo, hi
        lo = iand(p, M32) + iand(q, M32)
        hi = ishft(p, -32) + ishft(q, -32) + ishft(lo, -32)
        s = ior(ishft(iand(hi, M32), 32), iand(lo, M32))
    end function add64

    pure function mulmod32(p, q) result(s) ! p * q mod 2^32, for p, q < 2^32
        integer(i8), intent(in) :: p, q
        integer(i8) :: s
        s = iand(iand(p, M16) * q + ishft(iand(ishft(p, -16) * q, M16), 16), M32)
    end function mulmod32

    pure function mul64(p, q) result(s) ! p * q mod 2^64
        integer(i8), intent(in) :: p, q
        integer(i8) :: s, p0, p1, q0, q1, lo
        p0 = iand(p, M32)
        p1 = ishft(p, -32)
        q0 = iand(q, M32)
        q1 = ishft(q, -32)
        lo = add64(iand(p0, M16) * q0, ishft(ishft(p0, -16) * q0, 16)) ! full p0 * q0
        s = add64(lo, ishft(iand(mulmod32(p0, q1) + mulmod32(p1, q0), M32), 32))
    end function mul64

    function uniform(state, lo, hi) result(r)
        integer(i8), intent(inout) :: state
        real(dp), intent(in) :: lo, hi
        real(dp) :: r
        integer(i8) :: z
        state = add64(state, GOLDEN)
        z = state
        z = mul64(ieor(z, ishft(z, -30)), MIX1)
        z = mul64(ieor(z, ishft(z, -27)), MIX2)
        z = ieor(z, ishft(z, -31))
        r = lo + (((hi - lo) * real(ishft(z, -11), dp)) / 9007199254740992.0_dp) ! [0,1) * 2^53
    end function uniform

end program pour
