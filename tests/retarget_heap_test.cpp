// retarget as a library call (issue 16): the heap policy that makes the command fast
// (tools/app/app_solve.h PrepareHeapForCommand: one arena, a 32 MiB mmap threshold, nothing
// trimmed) belongs to the process that runs the command (RunRetarget), never to a caller of
// app::Retarget. This binary holds only these tests, so nothing else in the process has
// changed the heap before they look at it.
#include <malloc.h>

#include <cstdlib>
#include <memory>
#include <string>

#include <gtest/gtest.h>

#include "tests/real_data.h"
#include "tests/test_util.h"
#include "tools/app/app_solve.h"

namespace bvhfit {
namespace {

using testing::SharedDataset;
namespace data = testing::data;

#if defined(__SANITIZE_ADDRESS__)
constexpr bool kGlibcMalloc = false;  // ASan's allocator: no mmap threshold, mallopt does nothing
#else
constexpr bool kGlibcMalloc = true;
#endif

// Whether a block of `bytes` gets a map of its own (glibc's mmap threshold is below it).
bool MappedOnItsOwn(size_t bytes) {
  const size_t before = mallinfo2().hblks;
  void* volatile block = std::malloc(bytes);
  const size_t during = mallinfo2().hblks;
  std::free(block);
  return during == before + 1;
}

TEST(RetargetLibrary, WritesItsOutputsAndLeavesTheProcesssHeapSettingsAlone) {
  testing::TempDir dir;
  app::SolveArgs args;
  args.source = SharedDataset(data::kCmu);
  args.target = SharedDataset(data::kRobot);
  args.output = dir.File("out.bvh");
  std::shared_ptr<app::RetargetKept> kept;
  const Status s = app::Retarget(args, &kept);
  ASSERT_TRUE(s.ok()) << s.message();
  EXPECT_TRUE(kept) << "what the retarget made is handed to the caller";
  EXPECT_TRUE(testing::FileExists(dir.File("out.bvh")));
  EXPECT_TRUE(testing::FileExists(dir.File("out.cfg")));
  if (!kGlibcMalloc) GTEST_SKIP() << "the heap settings are glibc's; this build's allocator is the sanitizer's";
  // glibc maps a 30 MiB block on its own (its dynamic threshold rises only to the largest
  // mapped block freed, and this retarget frees none that large); after
  // PrepareHeapForCommand it would come from the heap.
  EXPECT_TRUE(MappedOnItsOwn(size_t{30} << 20)) << "app::Retarget changed the process's mmap threshold";
}

TEST(RetargetLibrary, TheCommandsEntrySetsTheHeapUp) {
  // The other side of the same rule: the CLI's entry prepares the heap (and keeps what the
  // retarget made until the exit), so the command keeps its speed.
  testing::TempDir dir;
  app::SolveArgs args;
  args.source = SharedDataset(data::kCmu);
  args.target = SharedDataset(data::kRobot);
  args.output = dir.File("out.bvh");
  ASSERT_EQ(app::RunRetarget(args), 0);
  EXPECT_TRUE(testing::FileExists(dir.File("out.bvh")));
  if (!kGlibcMalloc) GTEST_SKIP() << "the heap settings are glibc's; this build's allocator is the sanitizer's";
  EXPECT_FALSE(MappedOnItsOwn(size_t{30} << 20)) << "RunRetarget did not prepare the heap";
}

}  // namespace
}  // namespace bvhfit
