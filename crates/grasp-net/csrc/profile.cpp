// libtorch's Kineto profiler for `grasp bench-train --profile`: every ATen op and autograd node a
// training step runs, with its self time (its duration less that of the ops it called), summed
// per (op, input shapes). PyTorch's Python profiler does this bookkeeping in Python; tch has no
// binding for it, so the Rust side gets the sums as text.
#include <torch/csrc/autograd/profiler_kineto.h>

#include <algorithm>
#include <cstdlib>
#include <map>
#include <memory>
#include <sstream>
#include <string>
#include <vector>

#include "native.h"

namespace {

namespace prof = torch::profiler::impl;

prof::ProfilerConfig config() {
  return prof::ProfilerConfig(prof::ProfilerState::KINETO, /*report_input_shapes=*/true);
}

const std::set<prof::ActivityType>& activities() {
  static const std::set<prof::ActivityType> cpu{prof::ActivityType::CPU};
  return cpu;
}

std::string shapes_of(const torch::autograd::profiler::KinetoEvent& e) {
  if (!e.hasShapes()) return "";
  std::ostringstream s;
  bool first_input = true;
  for (const auto& shape : e.shapes()) {
    if (!first_input) s << ", ";
    first_input = false;
    s << "[";
    for (size_t i = 0; i < shape.size(); ++i) s << (i ? "," : "") << shape[i];
    s << "]";
  }
  return s.str();
}

struct Span {
  uint64_t start, end, children = 0;
  size_t event;
};

struct Sum {
  uint64_t calls = 0, self_ns = 0, total_ns = 0;
};

// Self times: per thread, ops nest (a call starts and ends inside its caller), so a stack of the
// open spans finds each op's caller.
std::string summarise(const std::vector<torch::autograd::profiler::KinetoEvent>& events) {
  std::map<uint64_t, std::vector<Span>> threads;
  for (size_t i = 0; i < events.size(); ++i) {
    const auto& e = events[i];
    if (e.deviceType() != c10::DeviceType::CPU || e.isAsync() || e.isHiddenEvent()) continue;
    threads[e.startThreadId()].push_back(Span{e.startNs(), e.endNs(), 0, i});
  }
  std::map<std::pair<std::string, std::string>, Sum> sums;
  for (auto& [tid, spans] : threads) {
    std::sort(spans.begin(), spans.end(), [](const Span& a, const Span& b) {
      return a.start != b.start ? a.start < b.start : a.end > b.end;
    });
    std::vector<Span*> open;
    for (auto& s : spans) {
      while (!open.empty() && open.back()->end <= s.start) open.pop_back();
      if (!open.empty()) open.back()->children += s.end - s.start;
      open.push_back(&s);
    }
    for (const auto& s : spans) {
      const auto& e = events[s.event];
      auto& sum = sums[{e.name(), shapes_of(e)}];
      const uint64_t total = s.end - s.start;
      sum.calls += 1;
      sum.total_ns += total;
      sum.self_ns += total > s.children ? total - s.children : 0;
    }
  }
  std::ostringstream out;
  for (const auto& [key, sum] : sums) {
    out << key.first << '\t' << key.second << '\t' << sum.calls << '\t' << sum.self_ns << '\t'
        << sum.total_ns << '\n';
  }
  return out.str();
}

}  // namespace

extern "C" char* grasp_profile_start() {
  GRASP_TRY_RETURN_ERROR("grasp_profile_start", {
    // Kineto's own log, unless asked for: on a machine without a GPU its CUDA probe prints an
    // error line that is no error of ours.
    setenv("KINETO_LOG_LEVEL", "5", /*overwrite=*/0);
    torch::autograd::profiler::prepareProfiler(config(), activities());
    torch::autograd::profiler::enableProfiler(config(), activities());
  })
}

// Stops the profiler; `*summary` gets one line per (op, shapes): name, shapes, calls, self ns,
// total ns, tab-separated (malloc'd, freed with grasp_native_free_error). The Chrome trace goes
// to `trace_path` unless it is null.
extern "C" char* grasp_profile_stop(const char* trace_path, char** summary) {
  GRASP_TRY_RETURN_ERROR("grasp_profile_stop", {
    *summary = nullptr;
    auto result = torch::autograd::profiler::disableProfiler();
    TORCH_CHECK(result, "the profiler was not running");
    if (trace_path) result->save(trace_path);
    *summary = grasp::malloc_copy(summarise(result->events()).c_str());
  })
}
