// An upload's parameters checked for form where the request is read (net/upload_parameters.h).
#include "net/upload_parameters.h"

#include <gtest/gtest.h>

namespace semap::net {
namespace {

std::string codeOf(const std::map<std::string, std::string>& parameters) {
  try {
    parseUploadParameters(parameters);
  } catch (const BadUploadParameter& e) {
    return e.code + ": " + e.what();
  }
  return "";
}

TEST(UploadParameters, ReadsEveryParameter) {
  const service::UploadRequest r = parseUploadParameters({{"name", "drive.mp4"},
                                                          {"calibration", "tum-fr1"},
                                                          {"classes", "camvid11"},
                                                          {"model", "enet-cityscapes"},
                                                          {"crf", "periodic"},
                                                          {"crf_every", "3"},
                                                          {"max_frames", "0"}});
  EXPECT_EQ(r.name, "drive.mp4");
  EXPECT_EQ(r.calibration, "tum-fr1");
  EXPECT_EQ(r.classes, "camvid11");
  EXPECT_EQ(r.model, "enet-cityscapes");
  EXPECT_EQ(r.crf, "periodic");
  EXPECT_EQ(r.crf_every, 3);
  EXPECT_EQ(r.max_frames, 0);
  const service::UploadRequest empty = parseUploadParameters({});
  EXPECT_TRUE(empty.model.empty() && empty.crf.empty() && empty.crf_every == 0);
  EXPECT_EQ(parseUploadParameters({{"calibration", R"({"width": 320})"}}).calibration,
            R"({"width": 320})");
}

TEST(UploadParameters, RefusesWhatIsMalformedNamingIt) {
  EXPECT_EQ(codeOf({{"colour", "red"}}), "bad_parameter: unknown parameter 'colour'");
  EXPECT_EQ(codeOf({{"crf", "sometimes"}}), "bad_parameter: crf must be final, periodic or off");
  EXPECT_EQ(codeOf({{"crf_every", "0"}}),
            "bad_parameter: crf_every must be an integer of at least 1");
  EXPECT_EQ(codeOf({{"max_frames", "12x"}}),
            "bad_parameter: max_frames must be an integer of at least 0");
  EXPECT_EQ(codeOf({{"classes", "coco"}}), "bad_parameter: unknown class set 'coco'");
  EXPECT_EQ(codeOf({{"model", "../../etc/passwd"}}), "bad_parameter: model must be a model's name");
  EXPECT_NE(codeOf({{"calibration", "tum-fr9"}}).find("bad_calibration: "), std::string::npos);
}

}  // namespace
}  // namespace semap::net
