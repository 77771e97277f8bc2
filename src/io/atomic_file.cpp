#include "io/atomic_file.hpp"

#include <fcntl.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <locale>
#include <sstream>
#include <stdexcept>
#include <string>

namespace shoal::io {
namespace {

std::string errno_text(int error_number) { return std::strerror(error_number); }

[[noreturn]] void throw_io_error(const std::string& what, int error_number) {
  throw std::runtime_error("shoal::io: " + what + ": " + errno_text(error_number));
}

/// Directory part of @p path, "." when it has none, so it can be opened for fsync.
std::string directory_of(const std::string& path) {
  const std::size_t slash = path.find_last_of('/');
  if (slash == std::string::npos) return ".";
  if (slash == 0) return "/";
  return path.substr(0, slash);
}

/// Owns a POSIX file descriptor so every early return and exception closes it.
class FileDescriptor {
 public:
  explicit FileDescriptor(int fd) : fd_(fd) {}
  ~FileDescriptor() {
    if (fd_ >= 0) ::close(fd_);
  }
  FileDescriptor(const FileDescriptor&) = delete;
  FileDescriptor& operator=(const FileDescriptor&) = delete;

  int get() const { return fd_; }
  bool valid() const { return fd_ >= 0; }

  /// Closes explicitly so the caller sees close() errors (NFS may report write errors only here).
  int close() {
    const int result = ::close(fd_);
    fd_ = -1;
    return result;
  }

 private:
  int fd_;
};

int fsync_retrying(int fd) {
  int result;
  do {
    result = ::fsync(fd);
  } while (result != 0 && errno == EINTR);
  return result;
}

/// Persists the directory entry created by a rename. Best effort: some file systems refuse
/// fsync on directories, and the data itself is already durable at this point.
void fsync_directory_best_effort(const std::string& directory) {
  FileDescriptor dir(::open(directory.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC));
  if (dir.valid()) fsync_retrying(dir.get());
}

void rename_or_throw(const std::string& tmp_path, const std::string& final_path) {
  if (std::rename(tmp_path.c_str(), final_path.c_str()) != 0) {
    throw_io_error("cannot rename '" + tmp_path + "' to '" + final_path + "'", errno);
  }
}

}  // namespace

std::string temporary_path_for(const std::string& final_path) {
  if (final_path.empty() || final_path.back() == '/') {
    throw std::runtime_error("shoal::io: not a file path: '" + final_path + "'");
  }
  const std::size_t slash = final_path.find_last_of('/');
  const std::string directory = slash == std::string::npos ? "" : final_path.substr(0, slash + 1);
  const std::string base = slash == std::string::npos ? final_path : final_path.substr(slash + 1);
  return directory + "." + base + ".tmp." + std::to_string(static_cast<long long>(::getpid()));
}

void commit_file(const std::string& tmp_path, const std::string& final_path) {
  {
    // Without this fsync a crash shortly after the rename can leave a zero-length final file on
    // ext4/xfs: the rename is journalled before the data blocks are written.
    FileDescriptor file(::open(tmp_path.c_str(), O_RDONLY | O_CLOEXEC));
    if (!file.valid()) {
      throw_io_error("cannot open '" + tmp_path + "' to commit it as '" + final_path + "'", errno);
    }
    if (fsync_retrying(file.get()) != 0) {
      throw_io_error("cannot fsync '" + tmp_path + "' before renaming it to '" + final_path + "'",
                     errno);
    }
  }
  rename_or_throw(tmp_path, final_path);
  fsync_directory_best_effort(directory_of(final_path));
}

void write_text_file_atomic(const std::string& path, const std::string& content) {
  const std::string tmp_path = temporary_path_for(path);
  try {
    FileDescriptor file(::open(tmp_path.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644));
    if (!file.valid()) {
      throw_io_error("cannot create temporary file '" + tmp_path + "' for '" + path + "'", errno);
    }
    const char* cursor = content.data();
    std::size_t remaining = content.size();
    while (remaining > 0) {
      const ssize_t written = ::write(file.get(), cursor, remaining);
      if (written < 0) {
        if (errno == EINTR) continue;
        throw_io_error("cannot write '" + tmp_path + "' for '" + path + "'", errno);
      }
      cursor += written;
      remaining -= static_cast<std::size_t>(written);
    }
    if (fsync_retrying(file.get()) != 0) {
      throw_io_error("cannot fsync '" + tmp_path + "' for '" + path + "'", errno);
    }
    if (file.close() != 0) {
      throw_io_error("cannot close '" + tmp_path + "' for '" + path + "'", errno);
    }
    rename_or_throw(tmp_path, path);
  } catch (...) {
    ::unlink(tmp_path.c_str());
    throw;
  }
  fsync_directory_best_effort(directory_of(path));
}

std::size_t trim_csv_rows_after(const std::string& path, double t_max) {
  std::ifstream in(path);
  if (!in) {
    if (::access(path.c_str(), F_OK) != 0) return 0;  // nothing logged yet
    throw std::runtime_error("shoal::io: cannot read '" + path + "'");
  }
  std::string line, kept;
  std::size_t dropped = 0, columns = 0;
  bool header = true;
  const auto commas = [](const std::string& text) { return static_cast<std::size_t>(std::count(text.begin(), text.end(), ',')); };
  while (std::getline(in, line)) {
    if (header) {
      kept += line + "\n";
      columns = commas(line);
      header = false;
      continue;
    }
    std::istringstream field(line.substr(0, line.find(',')));
    field.imbue(std::locale::classic());
    double t = 0;
    if (commas(line) != columns || !(field >> t) || t > t_max) {
      ++dropped;  // a later row, or a torn last line of a killed run (short of columns)
      continue;
    }
    kept += line + "\n";
  }
  if (in.bad()) throw std::runtime_error("shoal::io: cannot read '" + path + "'");
  in.close();
  if (dropped > 0) write_text_file_atomic(path, kept);
  return dropped;
}

}  // namespace shoal::io
