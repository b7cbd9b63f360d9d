// `bimloc locate FILE DIR/ --trajectory OUT.txt`: every frame of a directory in order, tracking on.
#pragma once

#include <string>
#include <vector>

#include "bimloc/model/building.h"
#include "bimloc/registration/locate.h"

namespace bimloc::apps {

struct SequenceRequest {
  std::string dir;         // DIR/*.pcd in name order
  std::string trajectory;  // TUM output: one line per frame with an ok pose
  std::string plan;        // optional floor-plan PNG with the track
  // Optional IMU.csv (survey/inertial/imu.h) in the ToF sensor's axes, on the frames' clock: its
  // attitude filter's gravity at each frame levels the global steps of frames that show no floor.
  std::string imu;
  bool as_json = false;
  bool quiet = false;  // no progress on stderr
};

// DIR/*.pcd in name order with their timestamps (DIR/groundtruth.txt's first column when it has a
// line per frame, else the frame numbers). Throws std::runtime_error for no frames.
struct FrameSequence {
  std::vector<std::string> frames;
  std::vector<double> stamps;
};
FrameSequence list_frame_sequence(const std::string& dir);

// Exit code: 0 when at least one frame was located, 1 otherwise (or on bad input).
// The map is the building's (built from it, or stored in its building database).
int run_locate_sequence(const model::Building& building, const registration::LocationMap& map,
                        const registration::LocateOptions& options, const SequenceRequest& request);

}  // namespace bimloc::apps
