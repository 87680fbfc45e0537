// nearest_name: the suggestion in "did you mean ...?" messages (flags, TOML keys).
#include "hybridlearn/base/error.hpp"

#include <gtest/gtest.h>

namespace hybridlearn {

TEST(NearestName, SuggestsOnlyAnUnambiguousTypo) {
  const std::vector<std::string> keys{"mode", "alpha", "alpha_decay", "boundaries", "gamma"};
  EXPECT_EQ(nearest_name("mdoe", keys), "mode");           // a swap of neighbours: one edit
  EXPECT_EQ(nearest_name("alhpa", keys), "alpha");
  EXPECT_EQ(nearest_name("bondaries", keys), "boundaries");  // one deletion
  EXPECT_EQ(nearest_name("alpha_decy", keys), "alpha_decay");
  EXPECT_EQ(nearest_name("xyz", keys), "");                // nothing near
  EXPECT_EQ(nearest_name("mdx", keys), "");                // 2 edits from "mode": too many for a short word
  EXPECT_EQ(nearest_name("gamme", keys), "gamma");
  // Two names equally near: no guess.
  EXPECT_EQ(nearest_name("cat", {"bat", "hat"}), "");
}

}  // namespace hybridlearn
