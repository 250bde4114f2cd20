// Where the host tools write: the one output layer every writer goes through
// (docs/output.md states the rules). Host only.
//
//  - `-` is standard output;
//  - a symlink is followed and what it points to is written;
//  - a regular file (or a new name in a writable directory) is written atomically: a temporary
//    file beside it, fsync, rename;
//  - a character device or a FIFO is written through (opened, written, closed);
//  - anything else (a directory, a socket, a block device, a name in a missing or read-only
//    directory, /proc) is refused with an InputError when the target is checked, which every
//    command does before its computation;
//  - an output that is one of the inputs, or another output, is refused by device and inode
//    (a new name by its canonical path), also before the computation;
//  - a directory of outputs is written into a staging directory beside it and renamed into
//    place as a whole, so a failure leaves the old directory as it was and no stray file.
#pragma once

#include <string>
#include <vector>

namespace endless
{

// Writes `contents` to `path` by the rules above (symlink followed, device or FIFO written
// through, otherwise atomically). Throws Error naming the path; refuses a directory or other
// kind of file with InputError.
void write_file_atomic(const std::string &path, const std::string &contents);

// One output file of a command, checked when constructed (before any work).
class OutputFile
{
  public:
    enum class Kind { standard_output, regular, stream };
    OutputFile() = default;
    // `option` names it in messages ("-o", "--c-array"). Throws InputError when the target
    // cannot be written (the nearest reason: missing directory, not writable, a directory...).
    OutputFile(const std::string &path, const std::string &option);
    // Writes everything at once (atomically for a regular file); throws Error.
    void write(const std::string &contents) const;
    const std::string &path() const { return path_; }
    const std::string &option() const { return option_; }
    Kind kind() const { return kind_; }
    // the file written: symlinks resolved ("" for standard output)
    const std::string &target() const { return target_; }

  private:
    std::string path_, option_, target_;
    Kind kind_ = Kind::standard_output;
};

// A file a command reads or writes, for same-file checks: `what` names it in messages
// ("the robot file", "-o").
struct FileRole {
    std::string what, path;
    bool output = false;
};
// Refuses (InputError) an output that is the same file as an input or as another output:
// existing files by device and inode, new names by their canonical path; standard output
// ('-') twice counts as the same. Inputs that do not exist are ignored (their loader says so).
void refuse_same_files(const std::vector<FileRole> &files);

// A directory of outputs. Construct before the work (checks it), stage() after the work,
// write the files into the staging path, then commit().
class OutputDir
{
  public:
    // `names`: every file the command may write there. An existing DIR (a symlink to one is
    // followed) may hold only those names, since it is replaced as a whole; its parent must
    // be writable; a missing DIR's nearest existing ancestor must be a writable directory.
    // `inputs`: files the command reads; one inside DIR is refused (it would be replaced).
    OutputDir(const std::string &dir, const std::string &option,
              const std::vector<std::string> &names, const std::vector<std::string> &inputs = {});
    OutputDir(const OutputDir &) = delete;
    OutputDir &operator=(const OutputDir &) = delete;
    ~OutputDir(); // removes a staging directory that was not committed
    // Creates the staging directory beside DIR; returns its path with a trailing '/'.
    std::string stage();
    // Puts the staged directory in DIR's place (the old DIR, when any, is removed).
    void commit();
    const std::string &dir() const { return dir_; } // as given
    // Refuses a file name staged() would not know (a programming error in the caller).
    void check_name(const std::string &name) const;

  private:
    std::string dir_, option_, real_, staging_;
    std::vector<std::string> names_;
    bool committed_ = false;
};

// Several output files beside each other (`endless monitor --csv` and its events file):
// staged in a directory beside the first, renamed into place together at commit().
class StagedFiles
{
  public:
    explicit StagedFiles(const std::vector<OutputFile> &files);
    StagedFiles(const StagedFiles &) = delete;
    StagedFiles &operator=(const StagedFiles &) = delete;
    ~StagedFiles();
    // where to write file k before commit(): its staging path, or the target itself for a
    // stream, "/dev/stdout" for standard output
    const std::string &path(size_t k) const { return staged_[k]; }
    void commit();

  private:
    std::vector<OutputFile> files_;
    std::vector<std::string> staged_;
    std::string dir_;
};

} // namespace endless
