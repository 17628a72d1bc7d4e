#include "tools/app/app_convert.h"

#include <cmath>
#include <cstdio>

#include <fmt/format.h>

#include "src/asf.h"
#include "src/bvh.h"
#include "src/io.h"
#include "tools/app/app.h"

namespace bvhfit::app {

int RunConvert(const ConvertArgs& args) {
  // The BVH written must read back: its frame time within the reader's bounds.
  const BvhReadOptions bounds;
  if (!(args.fps > 0) || !std::isfinite(args.fps) || !(1.0 / args.fps >= bounds.min_frame_time_s) ||
      !(1.0 / args.fps <= bounds.max_frame_time_s)) {
    return ReportError(Status::Error(fmt::format("--fps {}: expected a rate from {:g} to {:g} frames per second",
                                                 args.fps, 1.0 / bounds.max_frame_time_s,
                                                 1.0 / bounds.min_frame_time_s)));
  }
  std::vector<std::string> inputs = args.inputs;
  if (!args.asf.empty()) inputs.push_back(args.asf);
  if (Status s = CheckOutputNotInput(args.output, inputs); !s) return ReportError(s);
  MotionSourceOptions options;
  options.asf.frame_time_s = 1.0 / args.fps;
  options.asf.length_scale = args.scale;
  options.asf.cmu_metres = args.cmu_metres;
  RawBvh bvh;
  if (Status s = ReadMotionSource(args.inputs, args.asf, options, &bvh); !s) return ReportError(s);
  AtomicFile file;
  if (Status s = file.Open(args.output); !s) return ReportError(s);
  BvhWriteOptions write;
  write.decimals = args.decimals;
  if (Status s = WriteBvh(bvh, write, file.stream()); !s) {
    return ReportError(Status::Error(fmt::format("{}: {}", args.output, s.message())));
  }
  if (Status s = file.Commit(); !s) return ReportError(s);
  std::printf("%s: %d joints, %lld frames at %.6g fps\n", args.output.c_str(), bvh.num_joints(),
              static_cast<long long>(bvh.num_frames), args.fps);
  return kExitOk;
}

}  // namespace bvhfit::app
