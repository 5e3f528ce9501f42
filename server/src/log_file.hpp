#pragma once
// A simulation's log file in the state directory (docs/protocol.md "Durability"): the one owner of
// its file descriptor. append() writes whole lines and fsyncs before it returns, so what it
// returned from survives a crash of the process or the machine; it runs on the simulation's
// strand, never on an I/O thread.
#include <cstddef>
#include <string>
#include <vector>

namespace twomr::server {

class FileDescriptor {
 public:
  FileDescriptor() = default;
  explicit FileDescriptor(int fd) : fd_(fd) {}
  ~FileDescriptor();
  FileDescriptor(FileDescriptor&& other) noexcept : fd_(other.fd_) { other.fd_ = -1; }
  FileDescriptor& operator=(FileDescriptor&& other) noexcept;
  FileDescriptor(const FileDescriptor&) = delete;
  FileDescriptor& operator=(const FileDescriptor&) = delete;
  int get() const { return fd_; }
  bool valid() const { return fd_ >= 0; }

 private:
  int fd_ = -1;
};

class LogFile {
 public:
  // Opens the file for appending; `created`: a new (or emptied) file, whose directory entry is
  // fsynced too. Throws std::runtime_error naming the path.
  LogFile(std::string path, bool created);
  const std::string& path() const { return path_; }
  // Writes lines[from..) each with its newline, then fsyncs. Throws std::runtime_error.
  void append(const std::vector<std::string>& lines, std::size_t from);
  // Cuts the file to `bytes` (a torn last record) and fsyncs.
  void truncate(std::size_t bytes);
  // Closes and deletes the file.
  void remove();

 private:
  std::string path_;
  FileDescriptor fd_;
};

// Syncs a directory's entry list (after a file in it was created or removed).
void sync_directory(const std::string& directory);

}  // namespace twomr::server
