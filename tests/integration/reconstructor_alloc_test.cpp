// Fixed memory of the whole pipeline: a Reconstructor built from Limits runs
// synth `arm-across` (640x480, 30 colour frames, as the daemon hands it over)
// once cold; in the warm runs that follow no heap allocation comes from code
// of namespace boothscan::core, and what the libraries allocate inside core's
// calls is the same from run to run. Attribution is by call stack
// (tests/support/alloc_counter.h): an allocation is core's own when no shared
// library lies between the allocator and the innermost core function on the
// stack, so std::vector growth, a std::string built for an error, OpenMesh
// property growth and Eigen temporaries in core/ all count as core's.
#include <gtest/gtest.h>

#include <opencv2/core.hpp>

#include <cstdio>
#include <string>

#include "core/reconstructor.h"
#include "tests/support/alloc_counter.h"
#include "tests/support/synth_recordings.h"
#include "tests/support/opencv_threads.h"

namespace boothscan::test {
namespace {

std::string sites_text(const AllocationTrace& t) {
  std::string s;
  for (const AllocationSite& site : t.sites) {
    s += "    " + std::to_string(site.count) + "  " + site.function;
    if (!site.library.empty()) s += "  (inside " + site.library + ")";
    s += "\n";
  }
  return s;
}

struct WarmRun {
  AllocationCounts counts;
  AllocationTrace trace;
};

WarmRun traced_run(core::Reconstructor& reconstructor, const core::CaptureView& capture) {
  WarmRun out;
  AllocationScope scope;
  start_allocation_trace();
  auto model = reconstructor.run(capture);
  out.counts = scope.counts();        // before the attribution, which allocates
  out.trace = stop_allocation_trace();
  EXPECT_TRUE(model) << model.error().message;
  return out;
}

TEST(ReconstructorAllocations, AWarmRunAllocatesNothingInCoreAndTheSameInLibrariesEachTime) {
  if (!kAllocationCounting) GTEST_SKIP() << "the sanitizer owns malloc: allocations are not counted";
  const boothscan::test::OneOpenCvThread single_thread;  // a deterministic allocation count
  const Recording& rec = recording({synth::ScenarioId::ArmAcross, false});
  ASSERT_FALSE(rec.colors.empty());
  const core::CaptureView capture = rec.capture();
  core::Reconstructor reconstructor{core::Limits{}};
  {
    auto cold = reconstructor.run(capture);
    ASSERT_TRUE(cold) << cold.error().message;
  }
  const WarmRun second = traced_run(reconstructor, capture);
  const WarmRun third = traced_run(reconstructor, capture);
  for (const WarmRun* r : {&second, &third}) {
    const int run = r == &second ? 2 : 3;
    std::printf("reconstructor warm run %d: %ld allocations (%ld bytes): %ld by core/ itself, %ld by libraries inside "
                "core's calls, %ld outside core, %ld unattributed, %ld beyond the trace buffer\n%s",
                run, r->counts.total(), r->counts.bytes, r->trace.core_direct, r->trace.core_via_library,
                r->trace.outside_core, r->trace.unattributed, r->trace.dropped, sites_text(r->trace).c_str());
    EXPECT_EQ(r->trace.core_direct, 0) << "run " << run << ": allocations by core/ itself, expected none:\n"
                                       << sites_text(r->trace);
    EXPECT_EQ(r->trace.unattributed + r->trace.dropped, 0) << "run " << run << ": allocations not attributed";
    EXPECT_EQ(r->trace.total(), r->counts.total()) << "run " << run << ": traced vs counted allocations";
  }
  EXPECT_EQ(second.counts.total(), third.counts.total()) << "allocations in warm run 2 vs warm run 3";
  EXPECT_EQ(second.trace.core_via_library, third.trace.core_via_library)
      << "library allocations inside core's calls, run 2 vs run 3";
}

// The attribution itself: an allocation made directly in core/ code is seen
// as core's own, and one made here, outside core, is not.
TEST(ReconstructorAllocations, TheTraceAttributesAnAllocationInCoreToCore) {
  if (!kAllocationCounting) GTEST_SKIP() << "the sanitizer owns malloc: allocations are not counted";
  start_allocation_trace();
  // Limits no work to core: the Reconstructor's constructor allocates in core.
  { core::Reconstructor small{core::Limits{64, 48, 1, 100, 100, 200, 50, 1}}; }
  const AllocationTrace in_core = stop_allocation_trace();
  EXPECT_GT(in_core.core_direct, 0) << "constructing a Reconstructor allocates in core/";
  start_allocation_trace();
  static int* volatile here;  // volatile: the compiler may not drop the new/delete pair
  here = new int[100];
  const AllocationTrace outside = stop_allocation_trace();
  delete[] here;
  EXPECT_EQ(outside.core_direct, 0) << sites_text(outside);
  EXPECT_EQ(outside.outside_core, 1) << "one allocation in this test's own code";
}

}  // namespace
}  // namespace boothscan::test
