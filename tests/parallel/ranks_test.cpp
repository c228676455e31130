// Ranks without a launcher: one rank, and the collectives hand each value back as the only one
// (the program's behaviour, and every test's, when it is not started by mpirun or srun). The
// collectives on several ranks are checked through the program (reference_outputs_*_mpi3).
#include "parallel/ranks.hpp"

#include <gtest/gtest.h>

#include <string>
#include <vector>

namespace helica {
namespace {

TEST(Ranks, WithoutALauncherThereIsOneRankAndCollectivesReturnItsOwn) {
  const Ranks ranks;
  EXPECT_EQ(ranks.rank(), 0);
  EXPECT_EQ(ranks.size(), 1);
  EXPECT_TRUE(ranks.root());
  EXPECT_TRUE(ranks.any(true));
  EXPECT_FALSE(ranks.any(false));
  EXPECT_EQ(ranks.gather("a,b"), std::vector<std::string>{"a,b"});
  EXPECT_EQ(ranks.all_gather(""), std::vector<std::string>{""});
  ranks.barrier();
}

}  // namespace
}  // namespace helica
