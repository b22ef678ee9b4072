#include "shared_fs.h"

#include <sys/stat.h>
#include <sys/vfs.h>
#include <unistd.h>

#include <cerrno>
#include <csignal>
#include <cstdlib>
#include <string>

namespace segwave {

namespace fs = std::filesystem;

std::string network_fs_name(int64_t f_type) {
  // statfs(2) f_type magic numbers (linux/magic.h and the file systems' own sources). Compared
  // as 32 bits: f_type is a signed word, and 0xFF534D42 reads negative where it is 32 bits wide.
  switch (static_cast<uint32_t>(f_type)) {
    case 0x6969u: return "nfs";
    case 0x517Bu: return "smb";
    case 0xFF534D42u: return "cifs";
    case 0xFE534D42u: return "smb2";
    case 0x0BD00BD0u: return "lustre";
    case 0x47504653u: return "gpfs";
    case 0x00C36400u: return "cephfs";
    case 0x01021997u: return "9p";
    case 0x65735546u: return "fuse";  // sshfs, GlusterFS, s3fs ... (or a local FUSE file system)
    case 0x19830326u: return "beegfs";
    case 0xAAD7AAEAu: return "panfs";
    case 0x20030528u: return "orangefs";
    case 0x5346414Fu: return "afs";
    case 0x6B414653u: return "afs";
    case 0x73757245u: return "coda";
    case 0x564Cu: return "ncp";
    case 0x7461636Fu: return "ocfs2";
    case 0x01161970u: return "gfs2";
  }
  return "";
}

std::string network_fs_at(const fs::path& path) {
  if (const char* forced = std::getenv("SEGWAVE_TEST_FS_TYPE")) return network_fs_name(std::strtoll(forced, nullptr, 0));
  std::error_code ec;
  fs::path p = fs::absolute(path, ec);
  if (ec) p = path;
  // The directory may not exist yet (the output of a new study): ask its nearest parent.
  while (!p.empty() && !fs::exists(p, ec)) {
    if (p == p.parent_path()) break;
    p = p.parent_path();
  }
  struct statfs st {};
  if (::statfs(p.c_str(), &st) != 0) return "";
  return network_fs_name(static_cast<int64_t>(st.f_type));
}

std::string host_tag() {
  char buf[256] = {};
  if (::gethostname(buf, sizeof buf - 1) != 0 || buf[0] == '\0') return "unknown-host";
  std::string tag = buf;
  for (char& c : tag)
    if (!((c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') || c == '.' || c == '_' || c == '-'))
      c = '_';
  return tag;
}

std::string temporary_suffix() { return ".tmp-" + host_tag() + "-" + std::to_string(::getpid()); }

std::optional<TemporaryOwner> temporary_owner(const std::string& after_tmp) {
  const std::size_t dash = after_tmp.rfind('-');
  const std::string digits = dash == std::string::npos ? after_tmp : after_tmp.substr(dash + 1);
  if (digits.empty() || digits.size() > 9 || digits.find_first_not_of("0123456789") != std::string::npos)
    return std::nullopt;
  TemporaryOwner o;
  o.pid = std::stol(digits);
  if (dash != std::string::npos) {
    o.host = after_tmp.substr(0, dash);
    if (o.host.empty()) return std::nullopt;
  }
  return o;
}

bool temporary_is_stale(const TemporaryOwner& owner) {
  if (owner.host != host_tag()) return false;  // another host's process, or nobody knows whose
  if (owner.pid == ::getpid()) return false;
  return ::kill(static_cast<pid_t>(owner.pid), 0) != 0 && errno == ESRCH;
}

std::optional<FileStamp> file_stamp(const fs::path& path) {
  struct stat st {};
  if (::stat(path.c_str(), &st) != 0) return std::nullopt;
  FileStamp s;
  s.device = static_cast<uint64_t>(st.st_dev);
  s.inode = static_cast<uint64_t>(st.st_ino);
  s.size = static_cast<uint64_t>(st.st_size);
  s.mtime_ns = static_cast<int64_t>(st.st_mtim.tv_sec) * 1000000000 + st.st_mtim.tv_nsec;
  return s;
}

}  // namespace segwave
