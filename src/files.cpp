// Reading a whole file, and replacing one atomically: write a temporary file in the
// same directory (so that rename stays within one file system, where POSIX makes it
// atomic), fsync it, rename it, fsync the directory.
#include <cerrno>
#include <cstdarg>
#include <cstdio>
#include <string>
#include <system_error>

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include "error.hpp"
#include "io.hpp"

namespace gran {

namespace {

constexpr size_t kChunk = 1 << 20; // written out whenever the buffer holds this much

std::string reason(int error) { return std::error_code(error, std::generic_category()).message(); }

// Write all of [data, data + size) to fd; returns 0 or the errno of the failure.
int write_all(int fd, const char *data, size_t size) {
    while (size > 0) {
        const ssize_t done = ::write(fd, data, size);
        if (done < 0) {
            if (errno == EINTR) continue;
            return errno;
        }
        data += done;
        size -= static_cast<size_t>(done);
    }
    return 0;
}

} // namespace

std::string read_file(const std::string &path) {
    const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
    if (fd < 0) fail(GRAN_ERR_IO, "cannot read '" + path + "': " + reason(errno));
    struct stat st;
    std::string text;
    if (::fstat(fd, &st) == 0 && st.st_size > 0) text.reserve(static_cast<size_t>(st.st_size));
    char chunk[1 << 16];
    for (;;) {
        const ssize_t got = ::read(fd, chunk, sizeof chunk);
        if (got < 0 && errno == EINTR) continue;
        if (got < 0) {
            const int error = errno;
            ::close(fd);
            fail(GRAN_ERR_IO, "cannot read '" + path + "': " + reason(error));
        }
        if (got == 0) break;
        text.append(chunk, static_cast<size_t>(got));
    }
    ::close(fd);
    return text;
}

void write_atomically(const std::string &path, const std::string &bytes) {
    AtomicFile out(path);
    out.write(bytes.data(), bytes.size());
    out.commit();
}

AtomicFile::AtomicFile(const std::string &path) : path_(path) {
    const size_t slash = path.rfind('/');
    const std::string dir = slash == std::string::npos ? "." : path.substr(0, slash + 1);
    if (path.empty() || slash + 1 == path.size()) fail_io("writing", path.empty() ? ENOENT : EISDIR);
    // PATH.tmp.PID, or PATH.tmp.PID.N when another writer of this process holds that
    // name: O_EXCL gives each writer its own
    const std::string stem = path + ".tmp." + std::to_string(::getpid());
    for (unsigned n = 0; fd_ < 0; ++n) {
        temp_ = n ? stem + "." + std::to_string(n) : stem;
        fd_ = ::open(temp_.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC, 0666);
        if (fd_ < 0 && (errno != EEXIST || n == 1000)) {
            const int error = errno;
            temp_.clear();
            fail_io("creating a temporary file beside it (in '" + dir + "')", error);
        }
    }
    buffer_.reserve(kChunk + 4096);
}

AtomicFile::~AtomicFile() {
    if (fd_ >= 0) ::close(fd_);
    if (!temp_.empty()) ::unlink(temp_.c_str());
}

void AtomicFile::fail_io(const std::string &doing, int error) const {
    fail(GRAN_ERR_IO, "cannot write '" + path_ + "': " + doing + " failed: " + reason(error));
}

void AtomicFile::copy_target() {
    const int in = ::open(path_.c_str(), O_RDONLY | O_CLOEXEC);
    if (in < 0) {
        if (errno == ENOENT) return; // appending to nothing
        fail_io("reading it to append", errno);
    }
    flush();
    std::string chunk(kChunk, '\0');
    for (;;) {
        const ssize_t got = ::read(in, &chunk[0], chunk.size());
        if (got < 0 && errno == EINTR) continue;
        const int error = got < 0 ? errno : write_all(fd_, chunk.data(), static_cast<size_t>(got));
        if (got <= 0 || error) {
            ::close(in);
            if (got < 0) fail_io("reading it to append", error);
            if (error) fail_io("writing the temporary file", error);
            return;
        }
    }
}

void AtomicFile::write(const char *data, size_t size) {
    if (buffer_.size() + size > kChunk) flush();
    if (size >= kChunk) { // straight through
        if (const int error = write_all(fd_, data, size)) fail_io("writing the temporary file", error);
        return;
    }
    buffer_.append(data, size);
}

void AtomicFile::print(const char *format, ...) {
    char line[1024];
    va_list args;
    va_start(args, format);
    const int size = std::vsnprintf(line, sizeof line, format, args);
    va_end(args);
    if (size < 0) fail(GRAN_ERR_INTERNAL, "formatting a line of '" + path_ + "' failed");
    if (static_cast<size_t>(size) < sizeof line) {
        buffer_.append(line, static_cast<size_t>(size));
    } else { // a line this long is rare: format it again into room of its size
        const size_t old = buffer_.size();
        buffer_.resize(old + static_cast<size_t>(size) + 1);
        va_start(args, format);
        std::vsnprintf(&buffer_[old], static_cast<size_t>(size) + 1, format, args);
        va_end(args);
        buffer_.resize(old + static_cast<size_t>(size));
    }
    if (buffer_.size() >= kChunk) flush();
}

void AtomicFile::flush() {
    if (const int error = write_all(fd_, buffer_.data(), buffer_.size()))
        fail_io("writing the temporary file", error);
    buffer_.clear();
}

void AtomicFile::commit() {
    flush();
    if (::fsync(fd_) != 0) fail_io("flushing the temporary file to disk", errno);
    const int closed = ::close(fd_);
    fd_ = -1;
    if (closed != 0) fail_io("closing the temporary file", errno);
    if (::rename(temp_.c_str(), path_.c_str()) != 0) fail_io("renaming the temporary file over it", errno);
    temp_.clear();
    // the rename reaches the disk with the directory; the file is in place either way,
    // so a directory that cannot be opened or flushed is no failure of the write
    const size_t slash = path_.rfind('/');
    const std::string dir = slash == std::string::npos ? "." : slash == 0 ? "/" : path_.substr(0, slash);
    const int dfd = ::open(dir.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
    if (dfd >= 0) {
        ::fsync(dfd);
        ::close(dfd);
    }
}

} // namespace gran
