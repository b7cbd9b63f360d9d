// bench_simulate: ToF frames per second on one core, SR4000 preset with 4×4 supersampling, on the
// sample office floor, multipath off and on (target: >= 30 fps with multipath off).
// Median over 15 frames from 15 random poses (seed 1), after one warm-up frame.
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <string>
#include <vector>

#include "bimloc/model/citygml_reader.h"
#include "bimloc/survey/tof/poses.h"
#include "bimloc/survey/tof/simulate.h"

using namespace bimloc;

int main(int argc, char** argv) {
  const std::string data = argc > 1 ? argv[1] : BIMLOC_DATA_DIR;
  model::ReadOptions ro;
  ro.geodetic = false;
  const model::Building b = model::read_citygml(data + "/office_floor.gml", ro);
  const survey::Scene scene = survey::Scene::build(b);
  const survey::SensorModel sensor = survey::read_sensor(data + "/sensors/sr4000.json");
  survey::RandomPoseOptions po;
  po.count = 15;
  po.seed = 1;
  const auto poses = survey::random_poses(b, po);
  std::printf("bench simulate: office_floor.gml, %zu triangles, %dx%d px\n", scene.triangle_count(),
              sensor.camera.width, sensor.camera.height);
  struct Case {
    const char* label;
    survey::NoiseOptions noise;
  };
  survey::NoiseOptions off;
  off.multipath = false;
  survey::NoiseOptions on;
  on.multipath = true;
  const Case cases[] = {
      {"4x4 multipath=off", off}, {"4x4 multipath=on", on}, {"1x1 exact (--noise none)", survey::NoiseOptions::none()}};
  for (const Case& c : cases) {
    survey::simulate_frame(scene, sensor, poses[0].building_from_sensor, c.noise, 1, 0);  // warm-up
    std::vector<double> ms;
    std::size_t valid = 0;
    for (std::size_t i = 0; i < poses.size(); ++i) {
      const auto t0 = std::chrono::steady_clock::now();
      const survey::SimulatedFrame f =
          survey::simulate_frame(scene, sensor, poses[i].building_from_sensor, c.noise, 1, i);
      const auto t1 = std::chrono::steady_clock::now();
      ms.push_back(std::chrono::duration<double, std::milli>(t1 - t0).count());
      valid += f.image.valid_count();
    }
    std::sort(ms.begin(), ms.end());
    const double med = ms[ms.size() / 2];
    std::printf("bench simulate sr4000 %s median %.1f ms %.0f fps (min %.1f, max %.1f ms; %.0f%% valid pixels)\n",
                c.label, med, 1000.0 / med, ms.front(), ms.back(),
                100.0 * valid / (poses.size() * sensor.camera.width * sensor.camera.height));
  }
  return 0;
}
