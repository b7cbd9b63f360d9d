// Reference-image database and image-retrieval positioning.
//
// Build: reference photos with a room label (and optionally a pose, intrinsics, a depth image) are
// reduced to about 1 MP, local features are extracted (FAST corners + SIFT descriptors as the
// FAST-SURF stand-in of TC-Image, SIFT/RootSIFT, ORB, AKAZE), a k-means vocabulary is trained and
// every image gets a VLAD vector (Jégou et al., CVPR 2010) with signed square root (Jégou et al.,
// PAMI 2012 §III-B, α = 0.5), intra-normalisation (Arandjelović & Zisserman, CVPR 2013 §3) and a
// final L2. Keypoints of posed images get a 3D point and semantic class by casting rays into the
// building model (survey::Scene) or by back-projecting a registered depth image.
//
// Query: optional prior (x, y, radius) → VLAD top-k by cosine → Lowe ratio-test matching →
// geometric verification (USAC MAGSAC homography and fundamental matrix) → re-ranking by inliers →
// room + confidence, or Unknown when nothing verifies; with 2D–3D links the camera pose by PnP
// (USAC MAGSAC) refined by Levenberg–Marquardt on the inliers only.
//
// Storage: one SQLite file (see images.cpp for the schema), written in one transaction into a
// temporary file that is renamed on success. No OpenCV or SQLite type appears in this header.
#pragma once

#include <Eigen/Geometry>

#include <cstdint>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "bimloc/core/camera.h"
#include "bimloc/core/image.h"
#include "bimloc/core/progress.h"
#include "bimloc/core/status.h"
#include "bimloc/model/building.h"

namespace bimloc::survey {

// --- Features -----------------------------------------------------------------------------------

enum class FeatureType { FastSift, Sift, Orb, Akaze };
const char* to_string(FeatureType t);  // "fast-sift", "sift", "orb", "akaze"
std::optional<FeatureType> feature_type_from_string(const std::string& name);
bool is_binary(FeatureType t);  // ORB and AKAZE: Hamming descriptors

struct FeatureOptions {
  FeatureType type = FeatureType::FastSift;
  // ~1 MP: the working resolution QueryOptions' pixel thresholds are set for.
  int working_max_pixels = 1'000'000;  // px: larger images are reduced (INTER_AREA)
  int max_features = 4000;             // keypoints kept per image (strongest first); COLMAP keeps 8192 at full size
  int fast_threshold = 20;             // grey levels (FAST-9 of Rosten & Drummond; OpenCV's default is 10)
  double fast_size_px = 12;            // px: SIFT support diameter given to FAST corners (no scale of their own)
  bool root_sift = true;               // Hellinger kernel on SIFT (Arandjelović & Zisserman, CVPR 2012)
  // Salient-region selection (TC-Image): keep keypoints in the superpixels whose grey variance ×
  // entropy score is in the top `salient_fraction`; 0 = off. Superpixels by ximgproc SLIC.
  double salient_fraction = 0;
  int slic_region_px = 40;  // px: SLIC region size at working resolution
  void check() const;       // throws std::invalid_argument
  bool operator==(const FeatureOptions& o) const {
    return type == o.type && working_max_pixels == o.working_max_pixels && max_features == o.max_features &&
           fast_threshold == o.fast_threshold && fast_size_px == o.fast_size_px && root_sift == o.root_sift &&
           salient_fraction == o.salient_fraction && slic_region_px == o.slic_region_px;
  }
};

// Keypoints at working resolution and descriptors as bytes: SIFT descriptors are stored as 8-bit
// (OpenCV's CV_8U SIFT, values 0..255: no loss), RootSIFT is applied when they are used; ORB (32 B)
// and AKAZE (61 B) are bit strings.
struct ImageFeatures {
  int width = 0, height = 0;                  // working resolution
  double scale = 1;                           // working / full resolution
  std::vector<Eigen::Vector2f> keypoints_px;  // working-resolution pixels (centres at integers)
  std::vector<float> sizes_px, angles_deg;    // per keypoint
  int descriptor_bytes = 0;                   // per keypoint
  std::vector<std::uint8_t> descriptors;      // keypoints × descriptor_bytes, row-major
  std::size_t size() const { return keypoints_px.size(); }
};

ImageFeatures extract_features(const core::GrayImage& image, const FeatureOptions& options);

// An image for feature extraction at about `max_pixels`: a large JPEG is decoded at 1/2, 1/4 or 1/8
// by libjpeg's DCT scaling (decoding 12 MP dominates the time otherwise) as long as at least
// max_pixels remain; anything else through read_gray_image. EXIF orientation applied either way.
// A truncated JPEG (no end-of-image marker after its scan) throws std::runtime_error naming the file.
struct WorkingImage {
  core::GrayImage image;
  int full_width = 0, full_height = 0;  // px of the image as stored, orientation applied
};
WorkingImage read_working_image(const std::string& path, int max_pixels);
// The same from an image file's bytes, checked as read_image_file checks a file (`name` in errors).
WorkingImage decode_working_image(std::string_view bytes, const std::string& name, int max_pixels);

// --- Global descriptor ----------------------------------------------------------------------------

// The vector space the vocabulary and VLAD live in: RootSIFT/SIFT as 128 floats; binary descriptors
// unpacked to one float {0, 1} per bit, so that k-means and residuals are Euclidean and the squared
// distance between two unpacked descriptors equals their Hamming distance (our documented choice,
// as in binary VLAD of Van Opdenbosch et al., ICIP 2014).
std::vector<float> descriptor_vectors(const ImageFeatures& features, const FeatureOptions& options, int& dim);

struct Vocabulary {
  int k = 0, dim = 0;
  std::vector<float> centers;  // k × dim
};

struct VocabularyOptions {
  int k = 64;                 // words (Jégou et al. 2010 Table 1: k = 64 with SIFT)
  int max_training = 25'000;  // descriptors sampled for k-means (~400 per word at k = 64)
  int iterations = 20;        // Lloyd iterations at most (cv::kmeans, k-means++ seeding)
  std::uint64_t seed = 1;
  void check() const;
  bool operator==(const VocabularyOptions& o) const {
    return k == o.k && max_training == o.max_training && iterations == o.iterations && seed == o.seed;
  }
};

// k-means (cv::kmeans, k-means++ seeding) over a random sample of the vectors (n × dim).
// When fewer than k vectors exist, k is reduced to their number.
Vocabulary train_vocabulary(const std::vector<float>& vectors, int dim, const VocabularyOptions& options);

// VLAD (Jégou et al. 2010 eq. 1: v_k = Σ_{x: NN(x)=c_k} x − c_k), signed square root on each
// component, intra-normalisation (each k block to unit L2; empty blocks stay 0), then global L2.
// Size k × dim; all zero when there are no descriptors.
std::vector<float> compute_vlad(const std::vector<float>& vectors, const Vocabulary& vocabulary);

// --- Reference images ---------------------------------------------------------------------------

struct ReferenceImage {
  std::string name;                                       // id, unique: the file name as in the label file
  std::string path;                                       // file to read
  std::string room;                                       // label
  std::optional<Eigen::Isometry3d> building_from_camera;  // optical frame (x right, y down, z forward)
  std::optional<core::PinholeCamera> camera;              // at full resolution, orientation applied
  std::string depth_path;                                 // 16-bit PNG (mm), registered to the image; empty: none
};

// Reads LABELS.csv (`image,room`, optional header line `image,room`), checks every image exists and
// ids are unique; with `poses_path`: TUM (`name-or-stamp tx ty tz qx qy qz qw`, building_from_camera),
// COLMAP images.txt (camera_from_world, converted) or a Redwood .log (camera-to-world 4×4); a pose's
// id matches an image by file name, stem, or numeric stem ("3" ↔ "00003.jpg"). `camera_path`: one
// CAM.json for every image (scaled to each image's size); otherwise intrinsics from EXIF when it has
// a focal length. `depth_dir`: DIR/<stem>.png for each image that has one. Throws std::runtime_error
// naming the file and line.
std::vector<ReferenceImage> read_reference_images(const std::string& image_dir, const std::string& labels_csv,
                                                  const std::string& poses_path = {},
                                                  const std::string& camera_path = {},
                                                  const std::string& depth_dir = {});

// Poses by image id from a TUM, COLMAP images.txt or Redwood .log file (see above): id → building_from_camera.
struct NamedPose {
  std::string id;
  Eigen::Isometry3d building_from_camera = Eigen::Isometry3d::Identity();
};
std::vector<NamedPose> read_image_poses(const std::string& path);

// --- Database -----------------------------------------------------------------------------------

constexpr int kImageDbSchemaVersion = 1;

struct ImageRecord {
  std::string name, room;
  int full_width = 0, full_height = 0;  // px, orientation applied
  ImageFeatures features;
  std::optional<core::PinholeCamera> camera;  // working resolution
  std::optional<Eigen::Isometry3d> building_from_camera;
  // Per keypoint, when labelled: point in the building frame (NaN: none) and the class hit
  // (-1: none; a model::ObjectClass value for ray-cast labels).
  std::vector<Eigen::Vector3f> points_in_building;
  std::vector<std::int8_t> classes;
  std::vector<float> vlad;
  int labelled_points() const;
};

struct ImageDbOptions {
  FeatureOptions features;
  VocabularyOptions vocabulary;
  double depth_unit_m = 0.001;  // m per depth count (16-bit PNG in mm)
  double max_depth_m = 10;      // m: farther depth is not trusted
  double max_ray_m = 50;        // m: ray-cast hits farther than this are not labels
  core::ProgressFn progress;    // optional: (images done, images)
  void check() const;
};

struct ImageDatabase {
  int schema_version = kImageDbSchemaVersion;
  ImageDbOptions options;
  Vocabulary vocabulary;
  std::vector<ImageRecord> images;
  // The building frame of the model the labels came from, so that a pose can be given in the CRS.
  std::string frame_srs_name;  // empty: no model
  Eigen::Vector3d frame_origin_in_crs = Eigen::Vector3d::Zero();
  std::string provenance;  // JSON text: tool, time, inputs
};

struct BuildStats {
  int images = 0, keypoints = 0, points_raycast = 0, points_depth = 0;
  double extract_s = 0, vocabulary_s = 0, label_s = 0, total_s = 0;
};

// Extracts features, trains the vocabulary, computes VLAD, labels keypoints. `building` is used for
// ray casting where an image has a pose and a camera (may be null). Throws std::runtime_error
// naming the image on unreadable input or duplicate ids.
ImageDatabase build_image_database(const std::vector<ReferenceImage>& images, const model::Building* building,
                                   const ImageDbOptions& options, BuildStats* stats = nullptr);

// One SQLite file through PATH.tmp-XXXXXX + rename, in one transaction.
void write_image_database(const std::string& path, const ImageDatabase& db);
// Throws std::runtime_error naming the file when it is not a bimloc image database, has another
// schema version, or its parameters or blobs are inconsistent; with `expected` set, also when the
// database was built with other feature parameters.
ImageDatabase read_image_database(const std::string& path, const FeatureOptions* expected = nullptr);

// --- Query --------------------------------------------------------------------------------------

// A coarse position known beforehand: only posed images within radius_m of it are candidates.
struct AreaPrior {
  Eigen::Vector2d position_in_building = Eigen::Vector2d::Zero();  // m
  double radius_m = 0;
};

struct QueryOptions {
  int top_k = 5;         // VLAD shortlist that is verified
  double ratio = 0.8;    // Lowe 2004 §7.1: rejects 90 % of false, < 5 % of correct matches
  int min_inliers = 15;  // COLMAP's two-view default (min_num_inliers = 15)
  // Thresholds at working resolution (~1 MP). The homography's is a 2-D transfer error; the
  // fundamental matrix's a 1-D point-to-epipolar-line distance and its model has more freedom
  // (7 vs 4 points), so it gets the tighter bound to keep chance inliers on repeated lights down.
  double homography_px = 4.0;   // px: MAGSAC maximum threshold
  double fundamental_px = 2.0;  // px: epipolar distance
  double pnp_px = 4.0;          // px: PnP reprojection threshold
  int min_pnp_inliers = 12;     // 2D–3D inliers for a pose
  // Posed images within the prior's radius only; a pose outside the disc is not an answer (dropped,
  // the reason says so).
  std::optional<AreaPrior> prior;
  // A second room whose best verified image has at least this fraction of the best room's inliers:
  // the photo does not tell the rooms apart (a ceiling repeated from room to room), so the answer is
  // ambiguous with both.
  double room_ambiguity_ratio = 0.5;
  bool compute_pose = true;
  void check() const;
};

struct Candidate {
  int image = -1;    // index in ImageDatabase::images
  double score = 0;  // VLAD cosine
  int matches = 0;   // after the ratio test
  int inliers = 0;   // geometric verification: the larger of the two below
  int homography_inliers = 0, fundamental_inliers = 0;
  const char* model = "";  // "homography" / "fundamental" / ""
};

struct QueryResult {
  // failed: the room is unknown (reason says why); ambiguous: several rooms verify about equally.
  core::Status status = core::Status::failed;
  std::string room;                // the best room (also when ambiguous)
  std::vector<std::string> rooms;  // ambiguous: the rooms the photo cannot tell apart, best first
  double confidence = 0;           // inliers of the best room / inliers of all verified candidates
  std::vector<Candidate> top;      // verified first (by inliers), then by score
  bool has_pose = false;
  Eigen::Isometry3d building_from_camera = Eigen::Isometry3d::Identity();
  int pnp_correspondences = 0, pnp_inliers = 0;
  double pnp_rms_px = 0;
  double extract_ms = 0, retrieve_ms = 0, verify_ms = 0, pose_ms = 0;
  double match_ms = 0;  // the ratio-test matching part of verify_ms
  std::string reason;
};

// `camera` at the image's full resolution (orientation applied); needed for a pose.
QueryResult query_image_database(const ImageDatabase& db, const core::GrayImage& image,
                                 const std::optional<core::PinholeCamera>& camera, const QueryOptions& options = {});
// The same with features already extracted at the database's working resolution.
QueryResult query_image_database(const ImageDatabase& db, const ImageFeatures& features,
                                 const std::optional<core::PinholeCamera>& camera_working,
                                 const QueryOptions& options = {});

}  // namespace bimloc::survey
