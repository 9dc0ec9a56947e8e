// Writing outputs safely (cli.hpp, top): temporaries named after target and tool, flushed and
// renamed; special targets written into or refused; modes kept; a .gltf and its sidecars
// published together under a lock of their folder; temporaries removed on errors, on signals
// and, when a killed run left them, by the next run; every stdout write checked.
#include <dirent.h>
#include <fcntl.h>
#include <signal.h>
#include <sys/file.h>
#include <sys/stat.h>
#include <unistd.h>

#include <atomic>
#include <cerrno>
#include <climits>
#include <cstdio>
#include <cstring>
#include <map>
#include <memory>
#include <mutex>
#include <random>
#include <set>

#include "cli.hpp"
#include "cli_internal.hpp"
#include "wm/error.hpp"

namespace wmcli {

namespace {

// ---- live temporaries, for the signal handler -------------------------------------------------

// A fixed table the handler can walk without locks: slot state 0 = free, 1 = being filled,
// 2 = holds the path of a live temporary file.
constexpr int kSlots = 256;
constexpr std::size_t kPathMax = 4096;
char g_temp_path[kSlots][kPathMax];
std::atomic<int> g_temp_state[kSlots];

int register_temp(const std::string& path) {
  if (path.size() >= kPathMax) return -1;
  for (int i = 0; i < kSlots; ++i) {
    int expected = 0;
    if (g_temp_state[i].compare_exchange_strong(expected, 1)) {
      std::memcpy(g_temp_path[i], path.c_str(), path.size() + 1);
      g_temp_state[i].store(2);
      return i;
    }
  }
  return -1;  // more live temporaries than slots: the later ones are not removed on a signal
}

void unregister_temp(int slot) {
  if (slot >= 0) g_temp_state[slot].store(0);
}

extern "C" void remove_temps_and_die(int sig) {
  for (int i = 0; i < kSlots; ++i)
    if (g_temp_state[i].load() == 2) ::unlink(g_temp_path[i]);
  ::signal(sig, SIG_DFL);
  ::raise(sig);
}

// A temporary file beside its target, removed unless published. Its name says what it is:
// ".TARGET.TOOL.PID.tmp.RANDOM", so that a stale one is recognisable and removable.
class TempFile {
public:
  TempFile(const std::string& target, const std::string& tag) {
    static std::atomic<unsigned> counter{0};
    static const unsigned seed = std::random_device{}();
    for (int attempt = 0; attempt < 100; ++attempt) {
      char suffix[32];
      std::snprintf(suffix, sizeof suffix, "%s%08x", tag.c_str(), seed ^ (counter.fetch_add(1) * 2654435761u));
      path_ = dir_of(target) + "/." + base_name(target) + "." + tool_name() + "." + std::to_string(::getpid()) +
              ".tmp." + suffix;
      slot_ = register_temp(path_);
      fd_ = ::open(path_.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC, 0600);
      if (fd_ >= 0) return;
      int err = errno;
      unregister_temp(slot_);
      if (err != EEXIST) throw wm::OutputError(target, "", std::string("cannot create file: ") + std::strerror(err));
    }
    throw wm::OutputError(target, "", "cannot create a temporary file beside it");
  }
  ~TempFile() {
    if (fd_ >= 0) ::close(fd_);
    if (!published_) ::unlink(path_.c_str());
    unregister_temp(slot_);
  }
  TempFile(const TempFile&) = delete;
  TempFile& operator=(const TempFile&) = delete;

  const std::string& path() const { return path_; }
  int fd() const { return fd_; }
  // Closes the file (its data flushed to disk first); throws on a failed close.
  void finish(const std::string& target) {
    if (::fsync(fd_) != 0 && errno != EINVAL && errno != EROFS)
      throw wm::OutputError(target, "", std::string("cannot flush to disk: ") + std::strerror(errno));
    int rc = ::close(fd_);
    fd_ = -1;
    if (rc != 0) throw wm::OutputError(target, "", std::string("write failed: ") + std::strerror(errno));
  }
  void published() { published_ = true; }

private:
  std::string path_;
  int fd_ = -1, slot_ = -1;
  bool published_ = false;
};

void write_all(int fd, const std::vector<std::uint8_t>& bytes, const std::string& target) {
  std::size_t done = 0;
  while (done < bytes.size()) {
    ssize_t n = ::write(fd, bytes.data() + done, bytes.size() - done);
    if (n < 0 && errno == EINTR) continue;
    if (n < 0) throw wm::OutputError(target, "", std::string("write failed: ") + std::strerror(errno));
    done += std::size_t(n);
  }
}

// ---- stale temporaries of killed runs ---------------------------------------------------------

// ".X.wm-TOOL.PID.tmp.SUFFIX" → PID, or 0 when the name is not one of ours.
pid_t temp_owner(const std::string& name) {
  if (name.empty() || name[0] != '.') return 0;
  auto tmp = name.rfind(".tmp.");
  if (tmp == std::string::npos || tmp == 0) return 0;
  auto dot = name.rfind('.', tmp - 1);
  if (dot == std::string::npos) return 0;
  const std::string pid = name.substr(dot + 1, tmp - dot - 1);
  if (pid.empty() || pid.size() > 9 || pid.find_first_not_of("0123456789") != std::string::npos) return 0;
  auto tool = name.rfind('.', dot - 1);
  if (tool == std::string::npos || name.compare(tool + 1, 3, "wm-") != 0) return 0;
  return pid_t(std::stol(pid));
}

// Removes, once per folder and run, the temporaries whose process no longer exists.
void remove_stale_temps(const std::string& dir) {
  static std::mutex mutex;
  static std::set<std::string> cleaned;
  {
    std::lock_guard<std::mutex> lock(mutex);
    if (!cleaned.insert(dir).second) return;
  }
  DIR* d = ::opendir(dir.c_str());
  if (!d) return;
  while (const dirent* e = ::readdir(d)) {
    const pid_t pid = temp_owner(e->d_name);
    if (pid <= 0 || pid == ::getpid() || ::kill(pid, 0) == 0 || errno != ESRCH) continue;
    const std::string path = dir + "/" + e->d_name;
    struct stat st {};
    if (::lstat(path.c_str(), &st) == 0 && S_ISREG(st.st_mode)) ::unlink(path.c_str());
  }
  ::closedir(d);
}

// ---- targets ----------------------------------------------------------------------------------

enum class Target { absent, regular, write_into };

// What is at `path`, and whether it may be replaced (regular), created (absent) or written into
// (a character device or a FIFO). Directories, symbolic links, block devices and sockets are
// refused. An input is refused unless --in-place.
Target inspect_target(const std::string& path, struct stat* st) {
  if (::lstat(path.c_str(), st) != 0) {
    if (errno == ENOENT) return Target::absent;
    throw wm::OutputError(path, "", std::string("cannot write: ") + std::strerror(errno));
  }
  if (S_ISLNK(st->st_mode)) {
    // A link to a device or a FIFO (/dev/stdout) is written into; a link is never replaced.
    struct stat to {};
    if (::stat(path.c_str(), &to) == 0 && (S_ISCHR(to.st_mode) || S_ISFIFO(to.st_mode))) return Target::write_into;
    throw wm::OutputError(path, "", "is a symbolic link: refusing to replace it (write to the file it points to)");
  }
  if (S_ISDIR(st->st_mode)) throw wm::OutputError(path, "", "is a directory");
  const detail::RunState& rs = detail::state();
  if (S_ISREG(st->st_mode)) {
    if (!rs.in_place)
      for (const auto& id : rs.inputs)
        if (id.first == st->st_dev && id.second == st->st_ino)
          throw wm::UsageError(path + ": is one of the inputs: give --in-place to replace it, or another output name");
    return Target::regular;
  }
  if (S_ISCHR(st->st_mode) || S_ISFIFO(st->st_mode)) return Target::write_into;
  throw wm::OutputError(path, "", "is a block device or a socket: refusing to write to it");
}

// The main output of each input is claimed once per run.
void claim_output(const std::string& path) {
  detail::RunState& rs = detail::state();
  std::lock_guard<std::mutex> lock(rs.mutex);
  if (!rs.claimed.insert(path).second)
    throw wm::OutputError(path, "", "is also the output of another input of this run");
}

// Sidecar files (a .gltf's images and buffers) written in this run: two outputs may share one
// only if its content is the same, never silently replace each other's.
std::map<std::string, std::vector<std::uint8_t>>& sidecars_written() {
  static std::map<std::string, std::vector<std::uint8_t>> m;
  return m;
}

// `owned`: the sidecar is named after its output (a buffer), so replacing an older one is
// replacing the output itself; other sidecars (images keep their names) must not replace a
// different file.
void claim_sidecar(const std::string& target, const std::vector<std::uint8_t>& bytes, bool owned) {
  std::lock_guard<std::mutex> lock(detail::state().mutex);
  auto& written = sidecars_written();
  auto it = written.find(target);
  if (it != written.end()) {
    if (it->second != bytes)
      throw wm::OutputError(
          target, "",
          "another output of this run writes a different file under this name; write .glb or use separate folders");
    return;
  }
  struct stat st;
  if (!owned && ::stat(target.c_str(), &st) == 0) {
    std::vector<std::uint8_t> old;
    try {
      old = wm::read_file_bytes(target);
    } catch (const wm::InputError&) {
    }
    if (old != bytes)
      throw wm::OutputError(
          target, "",
          "exists with other content and would be replaced by this .gltf's sidecar; write .glb or another folder");
  }
  written.emplace(target, bytes);
}

mode_t process_umask() {
  static const mode_t mask = [] {
    mode_t m = ::umask(0);
    ::umask(m);
    return m;
  }();
  return mask;
}

// One file to publish: its temporary, and what it replaces.
struct Move {
  std::unique_ptr<TempFile> temp;
  std::string target;
  bool existed = false;
  std::unique_ptr<TempFile> backup;  // a hard link to the replaced file, for a rollback
};

// Writes `bytes` to a temporary beside `target`, with the replaced file's mode (and owner when
// permitted), or 0666 minus the umask for a new file.
Move stage(const std::string& target, const std::vector<std::uint8_t>& bytes, const struct stat* old) {
  Move m;
  m.target = target;
  m.existed = old != nullptr;
  m.temp = std::make_unique<TempFile>(target, "");
  if (old) {
    (void)::fchown(m.temp->fd(), old->st_uid, old->st_gid);  // allowed for root or the same owner
    ::fchmod(m.temp->fd(), old->st_mode & 07777);
  } else {
    ::fchmod(m.temp->fd(), 0666 & ~process_umask());
  }
  write_all(m.temp->fd(), bytes, target);
  m.temp->finish(target);
  return m;
}

// Holds an exclusive lock of a folder: writers of one .gltf (and its sidecars) in one folder
// publish one after the other, so their files are never mixed.
class FolderLock {
public:
  explicit FolderLock(const std::string& dir) : fd_(::open(dir.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC)) {
    if (fd_ >= 0)
      while (::flock(fd_, LOCK_EX) != 0 && errno == EINTR) {
      }
  }
  ~FolderLock() {
    if (fd_ >= 0) ::close(fd_);
  }
  void sync() const {
    if (fd_ >= 0) ::fsync(fd_);
  }
  FolderLock(const FolderLock&) = delete;
  FolderLock& operator=(const FolderLock&) = delete;

private:
  int fd_;
};

// Renames every staged file over its target, sidecars first; on a failure the targets already
// replaced get their old content back and the new ones are removed: all or nothing.
void publish(std::vector<Move>& moves, const FolderLock* lock) {
  if (moves.size() > 1)
    for (Move& m : moves)
      if (m.existed) {
        m.backup = std::make_unique<TempFile>(m.target, "b");
        ::unlink(m.backup->path().c_str());
        if (::link(m.target.c_str(), m.backup->path().c_str()) != 0) m.backup.reset();
      }
  for (std::size_t i = 0; i < moves.size(); ++i) {
    if (std::rename(moves[i].temp->path().c_str(), moves[i].target.c_str()) == 0) {
      moves[i].temp->published();
      continue;
    }
    const int err = errno;
    for (std::size_t k = 0; k < i; ++k) {  // roll back
      if (moves[k].backup) {
        if (std::rename(moves[k].backup->path().c_str(), moves[k].target.c_str()) == 0) moves[k].backup->published();
      } else if (!moves[k].existed) {
        ::unlink(moves[k].target.c_str());
      }
    }
    throw wm::OutputError(moves[i].target, "", std::string("cannot rename into place: ") + std::strerror(err));
  }
  if (lock) lock->sync();
}

void write_into(const std::string& path, const std::vector<std::uint8_t>& bytes) {
  const int fd = ::open(path.c_str(), O_WRONLY | O_NOCTTY | O_CLOEXEC);
  if (fd < 0) throw wm::OutputError(path, "", std::string("cannot write: ") + std::strerror(errno));
  try {
    write_all(fd, bytes, path);
  } catch (...) {
    ::close(fd);
    throw;
  }
  if (::close(fd) != 0) throw wm::OutputError(path, "", std::string("write failed: ") + std::strerror(errno));
}

bool is_binary(const std::vector<std::uint8_t>& b) {
  for (std::size_t i = 0; i < std::min<std::size_t>(b.size(), 4096); ++i)
    if (b[i] == 0) return true;
  return false;
}

void write_stdout(const wm::Output& out) {
  if (!out.sidecars.empty())
    throw wm::UsageError(
        "this .gltf output references sidecar files: give it a file name with -o, or use --format glb");
  if (::isatty(STDOUT_FILENO) && is_binary(out.bytes))
    throw wm::UsageError("refusing to write binary data to a terminal: use -o FILE or a pipe");
  print_stdout(std::string(out.bytes.begin(), out.bytes.end()));
}

}  // namespace

void write_output(const std::string& path, const wm::Output& out) {
  if (path == "-" || path.empty()) return write_stdout(out);
  claim_output(path);
  const std::string dir = dir_of(path);
  remove_stale_temps(dir);
  struct stat st {};
  const Target main = inspect_target(path, &st);
  if (main == Target::write_into) {
    if (!out.sidecars.empty())
      throw wm::OutputError(path, "",
                            "is not a regular file, and this .gltf needs sidecar files beside it: write .glb");
    return write_into(path, out.bytes);
  }
  // 1. Every file complete under a temporary name, with the mode of the file it replaces.
  std::vector<Move> moves;
  for (const wm::Resource& r : out.sidecars) {
    const std::string target = dir + "/" + r.uri;
    const std::string own = stem(path);
    const bool owned = r.uri.rfind(own + ".", 0) == 0 || r.uri.rfind(own + "_", 0) == 0;
    claim_sidecar(target, r.bytes, owned);
    struct stat sst {};
    const Target t = inspect_target(target, &sst);
    if (t == Target::write_into)
      throw wm::OutputError(target, "", "is not a regular file: refusing to replace it with a sidecar of " + path);
    moves.push_back(stage(target, r.bytes, t == Target::regular ? &sst : nullptr));
  }
  moves.push_back(stage(path, out.bytes, main == Target::regular ? &st : nullptr));
  // 2. All renamed, or none; several files under the folder's lock, so that concurrent writers
  //    of one .gltf never mix their files.
  std::unique_ptr<FolderLock> lock;
  if (moves.size() > 1) lock = std::make_unique<FolderLock>(dir);
  publish(moves, lock.get());
}

void write_output(const std::string& path, const std::vector<std::uint8_t>& bytes) {
  wm::Output out;
  out.bytes = bytes;
  write_output(path, out);
}

void print_stdout(const std::string& text) {
  static std::mutex mutex;
  std::lock_guard<std::mutex> lock(mutex);
  if (std::fwrite(text.data(), 1, text.size(), stdout) != text.size() || std::fflush(stdout) != 0) {
    const int err = errno;
    std::clearerr(stdout);
    const std::string why = err == EBADF   ? "stdout is closed"
                            : err == EPIPE ? "write failed: the reader of the pipe has gone (Broken pipe)"
                                           : std::string("write failed: ") + std::strerror(err);
    throw wm::OutputError("<stdout>", "", why);
  }
}

void detail::prepare_process() {
  // 1. A closed standard descriptor is reopened on /dev/null, so that no file opened later
  //    takes its number: read-only for stdout, whose writes then fail (exit 4, "closed").
  for (int fd = 0; fd <= 2; ++fd)
    if (::fcntl(fd, F_GETFD) == -1 && errno == EBADF) {
      int nfd = ::open("/dev/null", fd == 2 ? O_WRONLY : O_RDONLY);
      if (nfd >= 0 && nfd != fd) {
        ::dup2(nfd, fd);
        ::close(nfd);
      }
    }
  // 2. A closed pipe is a failed write (EPIPE), reported like any other, not a silent death.
  ::signal(SIGPIPE, SIG_IGN);
  // 3. Interrupted: the live temporaries go first.
  struct sigaction sa {};
  sa.sa_handler = remove_temps_and_die;
  sigemptyset(&sa.sa_mask);
  for (int sig : {SIGINT, SIGTERM, SIGHUP}) ::sigaction(sig, &sa, nullptr);
}

}  // namespace wmcli
