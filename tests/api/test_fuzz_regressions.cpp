// Inputs the fuzzer (scripts/fuzz) found or that guard its edge cases: each must be
// answered with a problem or a parse, never a crash. Files live in fuzz_regressions/.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <sstream>

#include "granular/api/request.hpp"

namespace granular::api {
namespace {

void check(const std::string& input) {
  const auto r = parse_run_request(input, RunLimits{});
  if (const auto* p = std::get_if<Problem>(&r)) {
    EXPECT_GE(p->status, 400);
    EXPECT_LT(p->status, 500);
    EXPECT_FALSE(p->to_json().dump(-1, ' ', false, nlohmann::json::error_handler_t::replace).empty());
  } else {
    EXPECT_EQ(std::get<ParsedRequest>(r).param_hash.size(), 64u);
  }
}

TEST(FuzzRegressions, HandWrittenEdgeCases) {
  for (const std::string& s : {std::string(""), std::string("\0", 1), std::string(100000, '['), std::string(50000, '{'),
                              std::string("{\"scenario\":\"drum\",\"seed\":18446744073709551615}"),
                              std::string("{\"scenario\":\"drum\",\"seed\":-9223372036854775808}"),
                              std::string("{\"scenario\":\"drum\",\"grains\":{\"count\":1e308}}"),
                              std::string("{\"scenario\":\"drum\",\"grains\":{\"count\":-1e308}}"),
                              std::string("{\"scenario\":\"drum\",\"drum\":{\"diameter\":1e999}}"),
                              std::string("{\"scenario\":\"drum\",\"\xff\xfe\":1}"),
                              std::string("{\"scenario\":\"drum\",\"preset\":\"\xc3\x28\"}"),
                              std::string("{\"scenario\":\"drum\",\"grains\":{\"model\":\"\\u0000\"}}"),
                              std::string("{\"scenario\":\"heap\",\"heap\":{\"platform_length\":-0.0}}"),
                              std::string("{\"scenario\":\"drum\",\"scenario\":\"heap\"}")}) {
    check(s);
  }
}

TEST(FuzzRegressions, CorpusFiles) {
  const std::filesystem::path dir = FUZZ_CORPUS_DIR;
  std::size_t n = 0;
  for (const auto& entry : std::filesystem::directory_iterator(dir)) {
    if (!entry.is_regular_file() || entry.path().filename() == "README") continue;
    std::ifstream in(entry.path(), std::ios::binary);
    std::stringstream ss;
    ss << in.rdbuf();
    SCOPED_TRACE(entry.path().filename().string());
    check(ss.str());
    ++n;
  }
  EXPECT_GT(n, 0u);
}

}  // namespace
}  // namespace granular::api
