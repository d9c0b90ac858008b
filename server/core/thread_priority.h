// Thread priorities: the processing and capture threads ahead of the network and worker
// threads, so that many viewers on few cores do not slow the pipeline. Linux: nice levels are
// per thread (setpriority on the thread id); lowering one needs CAP_SYS_NICE (root), raising
// it does not.
#pragma once

#include <string>

namespace ttv {

// Sets the calling thread's nice level (-20 .. 19); false when not permitted.
bool SetCurrentThreadNice(int nice);
// The calling thread's nice level.
int CurrentThreadNice();
// Names the calling thread (15 characters at most are kept), as top and gdb show it.
void SetCurrentThreadName(const std::string& name);

}  // namespace ttv
