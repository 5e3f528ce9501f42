#include "log_file.hpp"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <stdexcept>

namespace twomr::server {
namespace {

[[noreturn]] void fail(const std::string& what, const std::string& path) {
  throw std::runtime_error(what + " " + path + ": " + std::strerror(errno));
}

std::string directory_of(const std::string& path) {
  const auto slash = path.rfind('/');
  return slash == std::string::npos ? "." : (slash == 0 ? "/" : path.substr(0, slash));
}

}  // namespace

FileDescriptor::~FileDescriptor() {
  if (fd_ >= 0) ::close(fd_);
}

FileDescriptor& FileDescriptor::operator=(FileDescriptor&& other) noexcept {
  if (this != &other) {
    if (fd_ >= 0) ::close(fd_);
    fd_ = other.fd_;
    other.fd_ = -1;
  }
  return *this;
}

void sync_directory(const std::string& directory) {
  FileDescriptor dir(::open(directory.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC));
  if (!dir.valid()) fail("cannot open the directory", directory);
  if (::fsync(dir.get()) != 0) fail("cannot fsync the directory", directory);
}

LogFile::LogFile(std::string path, bool created) : path_(std::move(path)) {
  const int flags = O_WRONLY | O_APPEND | O_CREAT | O_CLOEXEC | (created ? O_TRUNC : 0);
  fd_ = FileDescriptor(::open(path_.c_str(), flags, 0600));
  if (!fd_.valid()) fail("cannot open the log", path_);
  if (created) sync_directory(directory_of(path_));
}

void LogFile::append(const std::vector<std::string>& lines, std::size_t from) {
  if (from >= lines.size()) return;
  std::string text;
  for (std::size_t i = from; i < lines.size(); ++i) {
    text += lines[i];
    text += '\n';
  }
  std::size_t written = 0;
  while (written < text.size()) {
    const ssize_t n = ::write(fd_.get(), text.data() + written, text.size() - written);
    if (n < 0) {
      if (errno == EINTR) continue;
      fail("cannot write the log", path_);
    }
    written += static_cast<std::size_t>(n);
  }
  // fdatasync: the data and the size are what a restart needs; the times are not.
  if (::fdatasync(fd_.get()) != 0) fail("cannot fsync the log", path_);
}

void LogFile::truncate(std::size_t bytes) {
  if (::ftruncate(fd_.get(), static_cast<off_t>(bytes)) != 0) fail("cannot truncate the log", path_);
  if (::fsync(fd_.get()) != 0) fail("cannot fsync the log", path_);
}

void LogFile::remove() {
  fd_ = FileDescriptor();
  if (::unlink(path_.c_str()) != 0 && errno != ENOENT) fail("cannot remove the log", path_);
  sync_directory(directory_of(path_));
}

}  // namespace twomr::server
