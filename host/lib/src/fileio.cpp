// Atomic file writes: a temporary file next to the target, fsync, then rename.
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <fcntl.h>
#include <sys/stat.h>
#include <string>
#include <unistd.h>

#include "endless/host/error.hpp"
#include "endless/host/output.hpp"

namespace endless {

void write_file_atomic(const std::string &path, const std::string &contents)
{
    std::string tmp = path + ".tmp.XXXXXX";
    int fd = mkstemp(tmp.data());
    if (fd < 0) {
        throw Error(path + ": cannot create a temporary file: " + std::strerror(errno));
    }
    const char *p = contents.data();
    size_t left = contents.size();
    while (left > 0) {
        ssize_t n = ::write(fd, p, left);
        if (n < 0) {
            if (errno == EINTR) {
                continue;
            }
            int e = errno;
            ::close(fd);
            ::unlink(tmp.c_str());
            throw Error(path + ": write failed: " + std::strerror(e));
        }
        p += n;
        left -= static_cast<size_t>(n);
    }
    // mkstemp creates 0600; give the file the mode a plain create would (0666 less umask)
    const mode_t mask = ::umask(0);
    ::umask(mask);
    if (::fchmod(fd, 0666 & ~mask) != 0 || ::fsync(fd) != 0 || ::close(fd) != 0) {
        int e = errno;
        ::unlink(tmp.c_str());
        throw Error(path + ": write failed: " + std::strerror(e));
    }
    if (std::rename(tmp.c_str(), path.c_str()) != 0) {
        int e = errno;
        ::unlink(tmp.c_str());
        throw Error(path + ": cannot rename the temporary file: " + std::strerror(e));
    }
    // make the rename itself durable
    const size_t slash = path.find_last_of('/');
    const std::string dir = (slash == std::string::npos) ? "." : (slash == 0 ? "/" : path.substr(0, slash));
    int dfd = ::open(dir.c_str(), O_RDONLY | O_DIRECTORY);
    if (dfd >= 0) {
        (void)::fsync(dfd);
        ::close(dfd);
    }
}

} // namespace endless
