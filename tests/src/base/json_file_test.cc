// ParseJson / ReadJsonFile and the shared field readers (regressions: deep
// nesting, duplicate keys, overflow, BOM, quoted excerpts).
#include "rtwin/src/base/json_file.h"

#include <cmath>
#include <string>

#include <gtest/gtest.h>

#include "rtwin/src/base/errors.h"
#include "rtwin/src/geometry.h"
#include "rtwin/src/geometry_io.h"
#include "rtwin/src/base/input_file.h"
#include "tests/test_support.h"

namespace rtw {
namespace {

using testing::WriteTemp;

TEST(JsonFileTest, DeepNestingIsRejectedWithItsPosition) {
  // 100,000 levels used to crash (stack overflow in dump() of the message).
  const std::string deep = "{\"p_BF\": " + std::string(100000, '[') + std::string(100000, ']') + "}";
  RTW_EXPECT_THROWS_MESSAGE(ParseJson(deep, "g.json"), InputError,
                            "^g\\.json:1:73: invalid JSON: nested deeper than 64 levels$");
  const std::string path = WriteTemp("deep_geometry.json", deep);
  RTW_EXPECT_THROWS_MESSAGE(LoadGeometry(path), InputError, "nested deeper than 64 levels");
  // Exactly the limit is fine.
  const std::string ok = std::string(kMaxJsonDepth, '[') + std::string(kMaxJsonDepth, ']');
  EXPECT_TRUE(ParseJson(ok, "ok").is_array());
}

TEST(JsonFileTest, DuplicateKeysAreRejected) {
  RTW_EXPECT_THROWS_MESSAGE(ParseJson("{\"a\": 1,\n \"b\": {\"c\": 2, \"c\": 3}}", "d.json"),
                            InputError,
                            "^d\\.json:2:16: invalid JSON: duplicate key \"c\" \\(first at line "
                            "2, column 8\\)$");
  // Escaped spellings of one key are one key.
  RTW_EXPECT_THROWS_MESSAGE(ParseJson("{\"a\": 1, \"\\u0061\": 2}", "e.json"), InputError,
                            "duplicate key \"a\"");
  // The same key in sibling objects is fine.
  EXPECT_NO_THROW(ParseJson("[{\"a\": 1}, {\"a\": 2}]", "f.json"));
}

TEST(JsonFileTest, OverflowAndSyntaxAreInputErrorsWithPosition) {
  RTW_EXPECT_THROWS_MESSAGE(ParseJson("{\n  \"d1\": 1e999}", "o.json"), InputError,
                            "^o\\.json:2:9: invalid JSON: number 1e999 is out of the range of a "
                            "double$");
  RTW_EXPECT_THROWS_MESSAGE(ParseJson("{\"a\": [1, 2,]}", "s.json"), InputError,
                            "^s\\.json:1:13: invalid JSON: syntax error");
  RTW_EXPECT_THROWS_MESSAGE(ParseJson("", "empty.json"), InputError, "^empty\\.json:1:1: ");
}

TEST(JsonFileTest, ByteOrderMarkIsSkipped) {
  EXPECT_EQ(ParseJson("\xEF\xBB\xBF{\"a\": 1}", "bom.json")["a"], 1);
  const std::string path = WriteTemp("bom.json", "\xEF\xBB\xBF[1, 2]");
  EXPECT_EQ(ReadJsonFile(path, "test").size(), 2u);
}

TEST(JsonFileTest, MessagesQuoteAtMost80Characters) {
  const nlohmann::json big = std::string(10 << 20, 'x');  // a 10 MB string
  // The whole message under 200 characters.
  RTW_EXPECT_THROWS_MESSAGE(JsonNumber(big, "big.json", "d1"), InputError,
                            "^big\\.json: field 'd1': expected a number, got \"x{3}[\\s\\S]{0,160}$");
}

TEST(JsonFileTest, FieldReaders) {
  const nlohmann::json j = ParseJson(R"({"n": 3, "f": 2.5, "s": "x", "comment": 5})", "r.json");
  EXPECT_EQ(JsonInteger(j["n"], "r.json", "n", 0, 10), 3);
  RTW_EXPECT_THROWS_MESSAGE(JsonInteger(j["n"], "r.json", "n", 5, 10), InputError,
                            "^r\\.json: field 'n': 3 is out of range \\[5, 10\\]$");
  RTW_EXPECT_THROWS_MESSAGE(JsonInteger(j["f"], "r.json", "f", 0, 10), InputError,
                            "expected an integer, got 2.5");
  RTW_EXPECT_THROWS_MESSAGE(JsonMember(j, "q", "r.json", "top"), InputError,
                            "^r\\.json: field 'top.q': missing$");
  RTW_EXPECT_THROWS_MESSAGE(JsonRejectUnknown(j, {"n", "f", "s", "comment"}, "r.json", ""),
                            InputError, "^r\\.json: field 'comment': expected a string, got 5$");
  RTW_EXPECT_THROWS_MESSAGE(JsonRejectUnknown(ParseJson(R"({"n": 1, "s": 2})", "r.json"),
                                              {"n", "comment"}, "r.json", "a"),
                            InputError, "field 'a.s': unknown field");
}

TEST(JsonFileTest, ResultsMustBeFinite) {
  nlohmann::json j = {{"a", 1.5}, {"n", 3}, {"s", "text"}, {"b", {{"c", {0.0, 2.0}}}}};
  RequireFiniteJson(j, "report.json");  // all finite: no error
  j["b"]["c"][1] = NAN;
  RTW_EXPECT_THROWS_MESSAGE(RequireFiniteJson(j, "report.json"), std::runtime_error,
                            testing::Exactly("report.json: 'b.c[1]' is not finite (nan)"));
  j = {{"snr_db", -INFINITY}};
  RTW_EXPECT_THROWS_MESSAGE(RequireFiniteJson(j, "x"), std::runtime_error,
                            testing::Exactly("x: 'snr_db' is not finite (-inf)"));
}

TEST(JsonFileTest, DevicesAndFoldersAreRefused) {
  RTW_EXPECT_THROWS_MESSAGE(ReadJsonFile(::testing::TempDir(), "placement"), InputError,
                            "is a folder, expected a placement file");
  // /dev/zero used to grow to 4 GB; now it stops at the input limit (a
  // small one here, to keep the test light).
  RTW_EXPECT_THROWS_MESSAGE(ReadInputFile("/dev/zero", "placement", 1 << 20), InputError,
                            "^/dev/zero: placement input is longer than the limit of 1 MiB");
  const std::string big = WriteTemp("big_input.json", std::string(2 << 20, ' '));
  RTW_EXPECT_THROWS_MESSAGE(ReadInputFile(big, "placement", 1 << 20), InputError,
                            "placement file is 2097152 bytes, more than the limit of 1 MiB");
}

}  // namespace
}  // namespace rtw
