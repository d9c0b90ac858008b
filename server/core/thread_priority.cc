#include "core/thread_priority.h"

#include <pthread.h>
#include <sys/resource.h>
#include <sys/syscall.h>
#include <unistd.h>

#include <cerrno>

namespace ttv {

bool SetCurrentThreadNice(int nice) {
  const auto tid = static_cast<id_t>(syscall(SYS_gettid));
  return setpriority(PRIO_PROCESS, tid, nice) == 0;
}

int CurrentThreadNice() {
  const auto tid = static_cast<id_t>(syscall(SYS_gettid));
  errno = 0;
  return getpriority(PRIO_PROCESS, tid);
}

void SetCurrentThreadName(const std::string& name) {
  (void)pthread_setname_np(pthread_self(), name.substr(0, 15).c_str());
}

}  // namespace ttv
