// Shared helpers for the native tests.
#pragma once
#include <gtest/gtest.h>

#include <filesystem>
#include <string>

#include "quadmatch/errors.h"
#include "quadmatch/shapes.h"

#define EXPECT_INPUT_ERROR(statement, fragment)                                                   \
  do {                                                                                            \
    try {                                                                                         \
      statement;                                                                                  \
      ADD_FAILURE() << "expected InputError containing '" << (fragment) << "'";                  \
    } catch (const quadmatch::InputError& e) {                                                    \
      EXPECT_NE(std::string(e.what()).find(fragment), std::string::npos) << "message: " << e.what(); \
      EXPECT_EQ(std::string(e.what()).find('\n'), std::string::npos) << "message is not one line"; \
    }                                                                                             \
  } while (0)

inline std::string testData(const std::string& name) { return std::string(QUADMATCH_TEST_DATA) + "/" + name; }

/// Path of a mesh in ../shared/meshes, or "" when the folder is absent (tests then skip).
inline std::string sharedMesh(const std::string& name) {
  std::string path = std::string(QUADMATCH_SHARED_MESHES) + "/" + name;
  return std::filesystem::exists(path) ? path : std::string();
}

/// Shape options for the analytic test meshes.
inline quadmatch::ShapeOptions res(int n, bool randomDiagonals = false, double jitter = 0.0) {
  quadmatch::ShapeOptions o;
  o.resolution = n;
  o.randomDiagonals = randomDiagonals;
  o.jitter = jitter;
  return o;
}
