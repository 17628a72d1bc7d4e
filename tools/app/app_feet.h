// Feet for the commands (issue 20): the source's legs by the mapping's roles, its contacts
// (src/contacts.h), `--feet plant` (cfg/foot_plant.h) and the feet measures
// (cfg/foot_measure.h), wired the same way for apply, retarget, batch, info and eval.
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "cfg/apply.h"
#include "cfg/cfg.h"
#include "cfg/foot_measure.h"
#include "cfg/foot_plant.h"
#include "cfg/root_path.h"
#include "src/bvh.h"
#include "src/contacts.h"
#include "src/rig.h"

namespace bvhfit::app {

// The source's legs: the joints with roles Left/Right UpperLeg, LowerLeg, Foot, Toes
// (heuristics/mapping.h AnalyseSkeleton), and each foot's points (ankle = the Foot joint;
// toe = the Toes joint, else the Foot's End Site). Legs without a Foot are left out.
struct SourceLegs {
  std::vector<LegChain> chains;
  std::vector<SourceFoot> feet;  // one per chain
  double leg_length = 0.0;       // source units (src/rig_measure.h EstimateLegLength, Y-up)
};
SourceLegs FindSourceLegs(const RawBvh& source);

// Contacts of every frame of `source` (a whole read, Y-up). An error says why there are
// none to find (no feet, no leg length). `frames` (optional): MakeBvhLocalFrames(source).
Status FindSourceContacts(const RawBvh& source, const SourceLegs& legs, SourceContacts* out,
                          const BvhLocalFrames* frames = nullptr);

// Text for `info --contacts`: per foot and point, the intervals "first-last (seconds)".
std::string FormatContacts(const SourceContacts& contacts);

// The source's side of the feet (its legs and contacts: no rig needed), for a caller that has
// the source before the rig (retarget finds them while the rig is read) and passes them to
// FeetFromOptions; the same as FeetFromOptions finds itself.
struct SourceFeet {
  SourceLegs legs;
  Status contacts_status;  // FindSourceContacts's answer
  SourceContacts contacts;
};
// `frames` (optional): MakeBvhLocalFrames(source), made beforehand (the same result).
SourceFeet FindSourceFeet(const RawBvh& source, const BvhLocalFrames* frames = nullptr);

// The target's up, floor and leg length for the measures and the plan
// (cfg/foot_measure.h TargetFeetFrameFor).
TargetFeetFrame TargetFeetFrameOf(const Rig& rig, const SourceContacts& contacts, const ApplyOptions& apply);

// What `--feet` and `--root-motion` did, for the summaries.
struct FeetSetup {
  SourceLegs legs;
  SourceContacts contacts;
  std::vector<LegChain> target_legs;
  TargetFeetFrame frame;
  std::shared_ptr<FootPlan> plan;  // set with --feet follow|plant (owned by apply->after_frame too)
  std::shared_ptr<StridePath> stride;  // set with --stride feet when the source has contacts
  std::string note;
};

// `--feet none|follow|plant`, `--root-motion keep|in-place|extract`, `--stride feet|scaled`
// for applying `cfg`. Checks the combinations (--classic refuses follow, plant, any root
// motion but keep and an explicit --stride feet); builds the root path (cfg/root_path.h)
// and the foot plan (cfg/foot_plant.h: follow or plant) and sets apply->after_frame:
// stride, then the feet, then root motion. `out_path` decides what extract may do. Needs
// the floor (apply->root_offset), scale and C already chosen. `feet` empty: follow, none
// with --classic; `stride` empty: feet, scaled with --classic. A source without foot
// contacts (or a rig without driven legs) keeps the scaled root and rotations-only legs
// then (the note says why); an explicit `feet` or `follow`/`plant` is an error.
// `source_feet` (optional): FindSourceFeet(source), made beforehand. `uncorrected`
// (optional): every frame of ApplyCfg(source, rig, cfg, *apply) as *apply is on entry (no
// after_frame), made beforehand (batch writes exactly that plus the hooks): the root path
// and the foot plan read it instead of applying the clip again. The same result either way.
Status FeetFromOptions(const std::string& feet, const std::string& root_motion, bool classic,
                       const std::string& out_path, const RawBvh& source, const Rig& rig, const Cfg& cfg,
                       ApplyOptions* apply, FeetSetup* out, const std::string& stride = "",
                       const SourceFeet* source_feet = nullptr, const TargetMotion* uncorrected = nullptr);

}  // namespace bvhfit::app
