// Files in and out: LAMMPS data files and dumps (lammps_io.cpp), VTK PolyData
// (vtk.cpp), and what they and checkpoints share (files.cpp): reading a whole file and
// replacing one atomically. Failures throw gran::Error with GRAN_ERR_IO or
// GRAN_ERR_FORMAT and a message naming the path.
#pragma once

#include <cstddef>
#include <string>

#include "system.hpp"

namespace gran {

// Adds the particles of a LAMMPS atom_style sphere data file to sys, all or nothing,
// as gran_read_lammps_data documents; returns how many.
size_t read_lammps_data(System &sys, const std::string &path);

// One frame of a LAMMPS text dump; with append, after the frames already in the file.
void write_lammps_dump(const System &sys, const std::string &path, bool append);

// The particles, and the walls clipped to [lo, hi], as VTK XML PolyData.
void write_vtk(const System &sys, const std::string &path);
void write_vtk_walls(const System &sys, const std::string &path, const double lo[3],
                     const double hi[3]);

// The whole file.
std::string read_file(const std::string &path);
// Replace path by a file holding bytes, through an AtomicFile.
void write_atomically(const std::string &path, const std::string &bytes);

// A file written in place of path, atomically: the text goes to a temporary file
// beside it, which commit() flushes to disk and renames over path (then flushes the
// directory, so that the rename is on disk too). Until then the target is untouched;
// without commit() the destructor removes the temporary file.
class AtomicFile {
public:
    explicit AtomicFile(const std::string &path);
    ~AtomicFile();
    AtomicFile(const AtomicFile &) = delete;
    AtomicFile &operator=(const AtomicFile &) = delete;

    // Copy what path holds now (nothing if it does not exist), to append to it.
    void copy_target();
    void write(const char *data, size_t size);
    // printf-style text.
    void print(const char *format, ...) __attribute__((format(printf, 2, 3)));
    void commit();

private:
    void flush();
    [[noreturn]] void fail_io(const std::string &doing, int error) const;

    std::string path_, temp_;
    int fd_ = -1;
    std::string buffer_;
};

} // namespace gran
