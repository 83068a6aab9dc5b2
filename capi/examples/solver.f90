! The heat equation of solver.c in Fortran 2003, calling tetcast's C ABI through
! iso_c_binding: the same grid, the same arithmetic in the same order, so its frames equal
! the C example's.
!
! Usage: solver_f90 SCENE.json OUTDIR [STEPS]

module tetcast
  use, intrinsic :: iso_c_binding
  implicit none

  interface
    integer(c_int) function tetcast_mesh_new(points, n_points, tets, n_tets, out) &
        bind(C, name="tetcast_mesh_new")
      import :: c_int, c_double, c_size_t, c_int32_t, c_ptr
      real(c_double), intent(in) :: points(*)
      integer(c_size_t), value :: n_points
      integer(c_int32_t), intent(in) :: tets(*)   ! uint32_t ids below 2^31
      integer(c_size_t), value :: n_tets
      type(c_ptr), intent(out) :: out
    end function

    integer(c_int) function tetcast_mesh_add_point_field(m, name, values, n_values) &
        bind(C, name="tetcast_mesh_add_point_field")
      import :: c_int, c_double, c_size_t, c_char, c_ptr
      type(c_ptr), value :: m
      character(kind=c_char), intent(in) :: name(*)
      real(c_double), intent(in) :: values(*)
      integer(c_size_t), value :: n_values
    end function

    integer(c_int) function tetcast_mesh_set_field(m, name, values, n_values) &
        bind(C, name="tetcast_mesh_set_field")
      import :: c_int, c_double, c_size_t, c_char, c_ptr
      type(c_ptr), value :: m
      character(kind=c_char), intent(in) :: name(*)
      real(c_double), intent(in) :: values(*)
      integer(c_size_t), value :: n_values
    end function

    integer(c_int) function tetcast_scene_size(scene_json, width, height) &
        bind(C, name="tetcast_scene_size")
      import :: c_int, c_int32_t, c_char
      character(kind=c_char), intent(in) :: scene_json(*)
      integer(c_int32_t), intent(out) :: width, height
    end function

    integer(c_int) function tetcast_render(m, scene_json, rgba, rgba_len) &
        bind(C, name="tetcast_render")
      import :: c_int, c_float, c_size_t, c_char, c_ptr
      type(c_ptr), value :: m
      character(kind=c_char), intent(in) :: scene_json(*)
      real(c_float), intent(out) :: rgba(*)
      integer(c_size_t), value :: rgba_len
    end function

    integer(c_int) function tetcast_write_png(path, rgba, width, height, background) &
        bind(C, name="tetcast_write_png")
      import :: c_int, c_float, c_int32_t, c_char
      character(kind=c_char), intent(in) :: path(*)
      real(c_float), intent(in) :: rgba(*)
      integer(c_int32_t), value :: width, height
      real(c_float), intent(in) :: background(4)
    end function

    type(c_ptr) function tetcast_last_error() bind(C, name="tetcast_last_error")
      import :: c_ptr
    end function

    subroutine tetcast_mesh_free(m) bind(C, name="tetcast_mesh_free")
      import :: c_ptr
      type(c_ptr), value :: m
    end subroutine

    integer(c_size_t) function c_strlen(s) bind(C, name="strlen")
      import :: c_size_t, c_ptr
      type(c_ptr), value :: s
    end function
  end interface

contains

  ! The calling thread's last error message as a Fortran string.
  function last_error() result(msg)
    character(len=:), allocatable :: msg
    type(c_ptr) :: p
    character(kind=c_char), pointer :: chars(:)
    integer :: n, i
    p = tetcast_last_error()
    n = int(c_strlen(p))
    call c_f_pointer(p, chars, [n])
    allocate(character(len=n) :: msg)
    do i = 1, n
      msg(i:i) = chars(i)
    end do
  end function

  ! Stop with the library's message when rc is not TETCAST_OK (0).
  subroutine check(rc, what)
    integer(c_int), intent(in) :: rc
    character(len=*), intent(in) :: what
    if (rc /= 0) then
      write (0, '(a, a, i0, a, a)') what, ' failed (code ', rc, '): ', last_error()
      stop 1
    end if
  end subroutine
end module tetcast

program solver
  use tetcast
  implicit none
  integer, parameter :: n = 16, np1 = n + 1
  real(c_double), parameter :: alpha = 0.125_c_double
  integer, parameter :: perm(3, 6) = reshape([0, 1, 2, 1, 2, 0, 2, 0, 1, 0, 2, 1, 2, 1, 0, 1, 0, 2], [3, 6])
  real(c_double), allocatable :: pts(:), t(:), tn(:)
  integer(c_int32_t), allocatable :: tets(:)
  real(c_float), allocatable :: rgba(:)
  real(c_float) :: background(4) = [0.0, 0.0, 0.0, 1.0]
  character(len=:), allocatable :: scene, outdir
  character(len=4096) :: arg
  character(len=16) :: frame
  integer(c_size_t) :: np, nt, p
  integer(c_int32_t) :: w, h, v(4), x
  integer :: i, j, k, s, a, c(3), step, steps, nt_i, u, length
  real(c_double) :: dx, dy, dz, r2, acc
  type(c_ptr) :: mesh

  if (command_argument_count() < 2) then
    write (0, '(a)') 'usage: solver_f90 SCENE.json OUTDIR [STEPS]'
    stop 2
  end if
  call get_command_argument(1, arg)
  inquire (file=trim(arg), size=length)
  allocate (character(len=length) :: scene)
  open (newunit=u, file=trim(arg), access='stream', form='unformatted', status='old')
  read (u) scene
  close (u)
  call get_command_argument(2, arg)
  outdir = trim(arg)
  steps = 10
  if (command_argument_count() > 2) then
    call get_command_argument(3, arg)
    read (arg, *) steps
  end if

  np = int(np1, c_size_t)**3
  nt = 6_c_size_t * int(n, c_size_t)**3
  allocate (pts(3 * np), t(np), tn(np), tets(4 * nt))
  do k = 0, n
    do j = 0, n
      do i = 0, n
        p = vid(i, j, k)
        pts(3 * p + 1) = -1.0_c_double + 2.0_c_double * real(i, c_double) / real(n, c_double)
        pts(3 * p + 2) = -1.0_c_double + 2.0_c_double * real(j, c_double) / real(n, c_double)
        pts(3 * p + 3) = -1.0_c_double + 2.0_c_double * real(k, c_double) / real(n, c_double)
      end do
    end do
  end do
  nt_i = 0
  do k = 0, n - 1
    do j = 0, n - 1
      do i = 0, n - 1
        do s = 1, 6
          c = [i, j, k]
          v(1) = int(vid(i, j, k), c_int32_t)
          do a = 1, 3
            c(perm(a, s) + 1) = c(perm(a, s) + 1) + 1
            v(a + 1) = int(vid(c(1), c(2), c(3)), c_int32_t)
          end do
          if (s >= 4) then
            x = v(3); v(3) = v(4); v(4) = x
          end if
          tets(4 * nt_i + 1:4 * nt_i + 4) = v
          nt_i = nt_i + 1
        end do
      end do
    end do
  end do
  do p = 0, np - 1
    dx = pts(3 * p + 1) - 0.3_c_double
    dy = pts(3 * p + 2) - 0.2_c_double
    dz = pts(3 * p + 3) - 0.1_c_double
    r2 = dx * dx + dy * dy + dz * dz
    if (r2 < 0.36_c_double) then
      t(p + 1) = 1.0_c_double - r2 / 0.36_c_double
    else
      t(p + 1) = 0.0_c_double
    end if
  end do

  call check(tetcast_mesh_new(pts, np, tets, nt, mesh), 'tetcast_mesh_new')
  call check(tetcast_mesh_add_point_field(mesh, 'T' // c_null_char, t, np), 'tetcast_mesh_add_point_field')
  call check(tetcast_scene_size(scene // c_null_char, w, h), 'tetcast_scene_size')
  allocate (rgba(4_c_size_t * int(w, c_size_t) * int(h, c_size_t)))

  do step = 0, steps
    if (step > 0) then
      do k = 0, n
        do j = 0, n
          do i = 0, n
            p = vid(i, j, k) + 1
            acc = 0.0_c_double
            if (i > 0) acc = acc + (t(vid(i - 1, j, k) + 1) - t(p))
            if (i < n) acc = acc + (t(vid(i + 1, j, k) + 1) - t(p))
            if (j > 0) acc = acc + (t(vid(i, j - 1, k) + 1) - t(p))
            if (j < n) acc = acc + (t(vid(i, j + 1, k) + 1) - t(p))
            if (k > 0) acc = acc + (t(vid(i, j, k - 1) + 1) - t(p))
            if (k < n) acc = acc + (t(vid(i, j, k + 1) + 1) - t(p))
            tn(p) = t(p) + alpha * acc
          end do
        end do
      end do
      t = tn
      call check(tetcast_mesh_set_field(mesh, 'T' // c_null_char, t, np), 'tetcast_mesh_set_field')
    end if
    call check(tetcast_render(mesh, scene // c_null_char, rgba, size(rgba, kind=c_size_t)), 'tetcast_render')
    write (frame, '(a, i2.2, a)') '/frame_', step, '.png'
    call check(tetcast_write_png(outdir // trim(frame) // c_null_char, rgba, w, h, background), 'tetcast_write_png')
    if (step == 0) call write_raw(outdir // '/frame_first.raw')
    if (step == steps) call write_raw(outdir // '/frame_last.raw')
  end do
  ! A wrong length is an error with a message, not a crash.
  if (tetcast_mesh_set_field(mesh, 'T' // c_null_char, t, 3_c_size_t) == 0) stop 1
  if (index(last_error(), '3 values given') == 0) stop 1
  call tetcast_mesh_free(mesh)
  write (*, '(a, i0, a, i0, a, i0, a, i0, a, i0, a, a)') 'solver (Fortran): ', steps, ' steps, ', np, &
    ' points, ', nt, ' tets, ', w, 'x', h, ' frames in ', outdir

contains

  ! 0-based id of grid point (i, j, k).
  integer(c_size_t) function vid(i, j, k)
    integer, intent(in) :: i, j, k
    vid = int(i, c_size_t) + np1 * (int(j, c_size_t) + np1 * int(k, c_size_t))
  end function

  subroutine write_raw(path)
    character(len=*), intent(in) :: path
    integer :: unit
    open (newunit=unit, file=path, access='stream', form='unformatted', status='replace')
    write (unit) rgba
    close (unit)
  end subroutine
end program solver
