// The output layer (outfile.hpp, docs/output.md): atomic regular files, devices and FIFOs
// written through, staged directories, same-file refusals.
#include "endless/host/outfile.hpp"

#include <dirent.h>
#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <map>
#include <string>
#include <system_error>

#include "endless/host/error.hpp"

namespace endless
{

namespace fs = std::filesystem;

namespace
{

std::string errno_text(int e)
{
    return std::strerror(e);
}

std::string dir_of(const std::string &path)
{
    const size_t slash = path.find_last_of('/');
    return slash == std::string::npos ? "." : (slash == 0 ? "/" : path.substr(0, slash));
}

std::string base_of(const std::string &path)
{
    const size_t slash = path.find_last_of('/');
    return slash == std::string::npos ? path : path.substr(slash + 1);
}

std::string strip_slashes(std::string p)
{
    while (p.size() > 1 && p.back() == '/') {
        p.pop_back();
    }
    return p;
}

// Follows symlinks in the last component (at most 40, as the kernel does); the result names
// the file that is written, whether or not it exists yet.
std::string follow_links(const std::string &path, const std::string &what)
{
    std::string p = path;
    for (int hops = 0; hops < 40; hops++) {
        struct stat st;
        if (::lstat(p.c_str(), &st) != 0 || !S_ISLNK(st.st_mode)) {
            return p;
        }
        std::string buf(4096, '\0');
        const ssize_t n = ::readlink(p.c_str(), buf.data(), buf.size() - 1);
        if (n < 0) {
            throw InputError(what + ": cannot read the symlink " + p + ": " + errno_text(errno));
        }
        buf.resize(static_cast<size_t>(n));
        p = buf.front() == '/' ? buf : dir_of(p) + "/" + buf;
    }
    throw InputError(what + ": too many levels of symbolic links");
}

void mode_for_new(int fd, const struct stat *old)
{
    mode_t mode;
    if (old != nullptr) {
        mode = old->st_mode & 07777;
    } else { // mkstemp creates 0600; give the file the mode a plain create would
        const mode_t mask = ::umask(0);
        ::umask(mask);
        mode = 0666 & ~mask;
    }
    (void)::fchmod(fd, mode);
}

void write_all(int fd, const std::string &contents, const std::string &path)
{
    const char *p = contents.data();
    size_t left = contents.size();
    while (left > 0) {
        const ssize_t n = ::write(fd, p, left);
        if (n < 0) {
            if (errno == EINTR) {
                continue;
            }
            throw Error(path + ": write failed: " + errno_text(errno));
        }
        p += n;
        left -= static_cast<size_t>(n);
    }
}

void fsync_dir(const std::string &dir)
{
    const int dfd = ::open(dir.c_str(), O_RDONLY | O_DIRECTORY);
    if (dfd >= 0) {
        (void)::fsync(dfd);
        ::close(dfd);
    }
}

void write_through(const std::string &target, const std::string &contents, const std::string &shown)
{
    const int fd = ::open(target.c_str(), O_WRONLY | O_NOCTTY | O_CLOEXEC);
    if (fd < 0) {
        throw Error(shown + ": cannot open: " + errno_text(errno));
    }
    try {
        write_all(fd, contents, shown);
    } catch (...) {
        ::close(fd);
        throw;
    }
    if (::close(fd) != 0) {
        throw Error(shown + ": write failed: " + errno_text(errno));
    }
}

void write_atomic_to(const std::string &target, const struct stat *old, const std::string &contents,
                     const std::string &shown)
{
    std::string tmp = target + ".tmp.XXXXXX";
    const int fd = ::mkstemp(tmp.data());
    if (fd < 0) {
        throw Error(shown + ": cannot create a temporary file: " + errno_text(errno));
    }
    try {
        write_all(fd, contents, shown);
    } catch (...) {
        ::close(fd);
        ::unlink(tmp.c_str());
        throw;
    }
    mode_for_new(fd, old);
    if (::fsync(fd) != 0 || ::close(fd) != 0) {
        const int e = errno;
        ::unlink(tmp.c_str());
        throw Error(shown + ": write failed: " + errno_text(e));
    }
    if (std::rename(tmp.c_str(), target.c_str()) != 0) {
        const int e = errno;
        ::unlink(tmp.c_str());
        throw Error(shown + ": cannot rename the temporary file: " + errno_text(e));
    }
    fsync_dir(dir_of(target));
}

const char *kind_name(mode_t m)
{
    return S_ISDIR(m)    ? "is a directory"
           : S_ISBLK(m)  ? "is a block device"
           : S_ISSOCK(m) ? "is a socket"
                         : "is not a regular file";
}

// A temporary file can be created (and renamed) in `dir`: tried, not guessed from the mode
// bits (root passes every access() test, /proc refuses creation).
void probe_dir(const std::string &dir, const std::string &what)
{
    struct stat st;
    if (::stat(dir.c_str(), &st) != 0) {
        throw InputError(what + ": directory " + dir +
                         (errno == ENOENT    ? " does not exist"
                          : errno == ENOTDIR ? " is not a directory"
                                             : ": " + errno_text(errno)));
    }
    if (!S_ISDIR(st.st_mode)) {
        throw InputError(what + ": " + dir + " is not a directory");
    }
    std::string tmp = (dir == "/" ? "" : dir) + "/.endless-probe.XXXXXX";
    const int fd = ::mkstemp(tmp.data());
    if (fd < 0) {
        throw InputError(what + ": cannot create a file in " + dir + ": " + errno_text(errno));
    }
    ::close(fd);
    ::unlink(tmp.c_str());
}

std::string identity(const std::string &path)
{
    if (path == "-") {
        return "stdout";
    }
    struct stat st;
    if (::stat(path.c_str(), &st) == 0) {
        return "inode:" + std::to_string(st.st_dev) + ":" + std::to_string(st.st_ino);
    }
    std::error_code ec;
    const fs::path c = fs::weakly_canonical(fs::absolute(path, ec), ec);
    return ec ? std::string() : "path:" + c.string();
}

} // namespace

void write_file_atomic(const std::string &path, const std::string &contents)
{
    const std::string target = follow_links(path, path);
    struct stat st;
    if (::stat(target.c_str(), &st) != 0) {
        if (errno != ENOENT) {
            throw Error(path + ": " + errno_text(errno));
        }
        write_atomic_to(target, nullptr, contents, path);
    } else if (S_ISREG(st.st_mode)) {
        write_atomic_to(target, &st, contents, path);
    } else if (S_ISCHR(st.st_mode) || S_ISFIFO(st.st_mode)) {
        write_through(target, contents, path);
    } else {
        throw InputError(path + ": " + kind_name(st.st_mode) + " (docs/output.md)");
    }
}

OutputFile::OutputFile(const std::string &path, const std::string &option)
    : path_(path), option_(option)
{
    const std::string what = option + " " + path;
    if (path.empty()) {
        throw InputError(option + ": expected a file name, or '-' for standard output");
    }
    if (path == "-") {
        kind_ = Kind::standard_output;
        return;
    }
    if (path.back() == '/') {
        throw InputError(what + ": expected a file name, not a directory");
    }
    target_ = follow_links(path, what);
    struct stat st;
    if (::stat(target_.c_str(), &st) != 0) {
        if (errno != ENOENT) {
            throw InputError(
                what + ": " +
                (errno == ENOTDIR ? "a parent is not a directory" : errno_text(errno)));
        }
        probe_dir(dir_of(target_), what);
        kind_ = Kind::regular;
    } else if (S_ISREG(st.st_mode)) {
        probe_dir(dir_of(target_), what);
        kind_ = Kind::regular;
    } else if (S_ISCHR(st.st_mode) || S_ISFIFO(st.st_mode)) {
        if (::access(target_.c_str(), W_OK) != 0) {
            throw InputError(what + ": " + errno_text(errno));
        }
        kind_ = Kind::stream;
    } else {
        throw InputError(what + ": " + kind_name(st.st_mode) + " (docs/output.md)");
    }
}

void OutputFile::write(const std::string &contents) const
{
    switch (kind_) {
    case Kind::standard_output:
        std::fflush(stdout);
        write_all(STDOUT_FILENO, contents, "standard output");
        break;
    case Kind::stream: write_through(target_, contents, path_); break;
    case Kind::regular: {
        struct stat st;
        const bool exists = ::stat(target_.c_str(), &st) == 0 && S_ISREG(st.st_mode);
        write_atomic_to(target_, exists ? &st : nullptr, contents, path_);
        break;
    }
    }
}

void refuse_same_files(const std::vector<FileRole> &files)
{
    std::vector<std::string> ids;
    for (const auto &f : files) {
        ids.push_back(identity(f.path));
    }
    for (size_t a = 0; a < files.size(); a++) {
        if (!files[a].output || ids[a].empty()) {
            continue;
        }
        for (size_t b = 0; b < files.size(); b++) {
            if (b == a || ids[b] != ids[a] || (files[b].output && b < a)) {
                continue;
            }
            throw InputError(files[a].what + " " + files[a].path + ": the same file as " +
                             files[b].what + " " + files[b].path +
                             (files[b].output ? "" : " (it would be overwritten)"));
        }
    }
}

OutputDir::OutputDir(const std::string &dir, const std::string &option,
                     const std::vector<std::string> &names, const std::vector<std::string> &inputs)
    : dir_(dir), option_(option), names_(names)
{
    const std::string what = option + " " + dir;
    if (dir.empty()) {
        throw InputError(option + ": expected a directory name");
    }
    if (dir == "-") {
        throw InputError(what + ": a directory of files cannot go to standard output");
    }
    std::string p = follow_links(strip_slashes(dir), what);
    std::error_code ec;
    fs::path abs = fs::absolute(p, ec);
    if (ec) {
        throw InputError(what + ": " + ec.message());
    }
    struct stat st;
    if (::stat(p.c_str(), &st) == 0) {
        if (!S_ISDIR(st.st_mode)) {
            throw InputError(what + ": exists and is not a directory");
        }
        real_ = fs::canonical(abs, ec).string();
        if (ec || real_ == "/") {
            throw InputError(what + ": cannot be replaced as a whole");
        }
        DIR *d = ::opendir(real_.c_str());
        if (d == nullptr) {
            throw InputError(what + ": " + errno_text(errno));
        }
        std::string stray;
        while (const dirent *e = ::readdir(d)) {
            const std::string n = e->d_name;
            if (n == "." || n == "..") {
                continue;
            }
            bool known = false;
            for (const auto &k : names_) {
                known = known || k == n;
            }
            if (!known && stray.empty()) {
                stray = n;
            }
        }
        ::closedir(d);
        if (!stray.empty()) {
            throw InputError(what + ": holds '" + stray +
                             "', which this command does not write; the directory is replaced "
                             "as a whole, so give a new or empty one (docs/output.md)");
        }
        probe_dir(dir_of(real_), what);
        for (const auto &in : inputs) {
            const fs::path c = fs::weakly_canonical(fs::absolute(in, ec), ec);
            if (!ec && c.string().compare(0, real_.size() + 1, real_ + "/") == 0) {
                throw InputError(what + ": holds the input " + in + " (it would be replaced)");
            }
        }
    } else {
        if (errno != ENOENT) {
            throw InputError(
                what + ": " +
                (errno == ENOTDIR ? "a parent is not a directory" : errno_text(errno)));
        }
        real_ = fs::weakly_canonical(abs, ec).string();
        if (ec) {
            throw InputError(what + ": " + ec.message());
        }
        // the nearest existing ancestor must take new entries
        fs::path probe = fs::path(real_).parent_path();
        while (!fs::exists(probe, ec) && probe.has_parent_path() && probe.parent_path() != probe) {
            probe = probe.parent_path();
        }
        probe_dir(probe.string(), what);
    }
}

OutputDir::~OutputDir()
{
    if (!staging_.empty() && !committed_) {
        std::error_code ec;
        fs::remove_all(staging_, ec);
    }
}

std::string OutputDir::stage()
{
    std::error_code ec;
    const std::string parent = dir_of(real_);
    fs::create_directories(parent, ec);
    if (ec) {
        throw Error(dir_ + ": cannot create " + parent + ": " + ec.message());
    }
    std::string tmpl = real_ + ".tmp.XXXXXX";
    if (::mkdtemp(tmpl.data()) == nullptr) {
        throw Error(dir_ + ": cannot create a staging directory: " + errno_text(errno));
    }
    staging_ = tmpl;
    struct stat st;
    const mode_t mask = ::umask(0);
    ::umask(mask);
    (void)::chmod(staging_.c_str(),
                  ::stat(real_.c_str(), &st) == 0 ? (st.st_mode & 07777) : (0777 & ~mask));
    return staging_ + "/";
}

void OutputDir::commit()
{
    if (staging_.empty() || committed_) {
        throw Error(dir_ + ": nothing staged to commit");
    }
    for (const auto &e : fs::directory_iterator(staging_)) {
        const std::string n = e.path().filename().string();
        bool known = false;
        for (const auto &k : names_) {
            known = known || k == n;
        }
        if (!known) { // the next run would refuse this directory
            throw Error(dir_ + ": internal: '" + n +
                        "' is not among the names this command writes");
        }
    }
    struct stat st;
    if (::stat(real_.c_str(), &st) != 0) {
        if (std::rename(staging_.c_str(), real_.c_str()) != 0) {
            throw Error(dir_ + ": cannot rename the staging directory: " + errno_text(errno));
        }
    } else {
        // swap the two in one step where the file system can, else two renames
        if (::renameat2(AT_FDCWD, staging_.c_str(), AT_FDCWD, real_.c_str(), RENAME_EXCHANGE) !=
            0) {
            const std::string old = staging_ + ".old";
            if (std::rename(real_.c_str(), old.c_str()) != 0) {
                throw Error(dir_ + ": cannot move the old directory aside: " + errno_text(errno));
            }
            if (std::rename(staging_.c_str(), real_.c_str()) != 0) {
                const int e = errno;
                (void)std::rename(old.c_str(), real_.c_str());
                throw Error(dir_ + ": cannot rename the staging directory: " + errno_text(e));
            }
            (void)std::rename(old.c_str(), staging_.c_str());
        }
        std::error_code ec;
        fs::remove_all(staging_, ec); // the old directory, now under the staging name
    }
    committed_ = true;
    fsync_dir(dir_of(real_));
}

StagedFiles::StagedFiles(const std::vector<OutputFile> &files) : files_(files)
{
    for (const auto &f : files_) {
        if (f.kind() == OutputFile::Kind::regular && dir_.empty()) {
            std::string tmpl = f.target() + ".tmp.XXXXXX";
            if (::mkdtemp(tmpl.data()) == nullptr) {
                throw Error(f.path() + ": cannot create a staging directory: " + errno_text(errno));
            }
            dir_ = tmpl;
        }
    }
    for (size_t k = 0; k < files_.size(); k++) {
        const OutputFile &f = files_[k];
        staged_.push_back(f.kind() == OutputFile::Kind::regular
                              ? dir_ + "/" + std::to_string(k) + "-" + base_of(f.target())
                          : f.kind() == OutputFile::Kind::stream ? f.target()
                                                                 : std::string("/dev/stdout"));
    }
}

StagedFiles::~StagedFiles()
{
    if (!dir_.empty()) {
        std::error_code ec;
        fs::remove_all(dir_, ec);
    }
}

void StagedFiles::commit()
{
    for (size_t k = 0; k < files_.size(); k++) {
        if (files_[k].kind() != OutputFile::Kind::regular) {
            continue;
        }
        const int fd = ::open(staged_[k].c_str(), O_RDONLY);
        if (fd >= 0) {
            (void)::fsync(fd);
            ::close(fd);
        }
        if (std::rename(staged_[k].c_str(), files_[k].target().c_str()) != 0) {
            throw Error(files_[k].path() + ": cannot rename the staged file: " + errno_text(errno));
        }
    }
    if (!dir_.empty()) {
        fsync_dir(dir_of(files_.front().target()));
    }
}

} // namespace endless
