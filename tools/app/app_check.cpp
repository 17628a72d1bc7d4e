#include "tools/app/app_check.h"

#include "solver/solve.h"
#include "tools/app/app.h"

namespace bvhfit::app {

Status CheckLoaded(const CheckArgs& args, const RawBvh& source, const Rig& target, const std::string& cfg_text,
                   CheckReport* report, CheckOptions* options) {
  CheckOptions chosen;
  chosen.threshold_deg = args.threshold_deg;
  chosen.classic = args.classic;
  chosen.scale = args.scale;
  chosen.floor = args.floor;
  if (Status s = ParseSourcePose(args.source_pose, &chosen.source_pose, &chosen.reference_frame); !s) return s;
  if (Status s = TargetAxesFromOption(args.target_up, target, &chosen.target_from_source_axes); !s) return s;
  report->source_path = args.source;
  report->target_path = args.target;
  report->cfg_path = args.cfg;
  if (options) *options = chosen;
  return CheckCfg(source, target, cfg_text, chosen, report);
}

}  // namespace bvhfit::app
