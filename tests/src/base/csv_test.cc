#include "rtwin/src/base/csv.h"

#include <filesystem>
#include <fstream>

#include <gtest/gtest.h>

#include "tests/test_support.h"

namespace rtw {
namespace {

using testing::WriteTemp;


TEST(CsvTest, ReadsHeaderRowsAndComments) {
  const std::string path =
      WriteTemp("ok.csv", "# units: mm\n\na, b ,c\r\n1,2, 3\n# mid\n4,5,6\n");
  const CsvTable t = ReadCsv(path);
  ASSERT_EQ(t.header.size(), 3u);
  EXPECT_EQ(t.header[1], "b");
  EXPECT_EQ(t.header_line, 3);
  ASSERT_EQ(t.rows.size(), 2u);
  EXPECT_EQ(t.rows[1].line, 6);
  EXPECT_DOUBLE_EQ(t.Number(t.rows[0], 2), 3.0);
  EXPECT_EQ(t.rows[0].columns[2], 6);
  ASSERT_EQ(t.comments.size(), 2u);
  EXPECT_EQ(t.comments[0].second, " units: mm");
}

TEST(CsvTest, WhitespaceSeparatedWithoutHeader) {
  const std::string path = WriteTemp("ws.txt", "1  2\t3\n 4 5 6\n");
  const CsvTable t = ReadCsv(path, ' ', false);
  ASSERT_EQ(t.rows.size(), 2u);
  EXPECT_DOUBLE_EQ(t.Number(t.rows[1], 0), 4.0);
  EXPECT_EQ(t.rows[1].columns[0], 2);
}

TEST(CsvTest, ErrorsArePinned) {
  const std::string bad_count = WriteTemp("count.csv", "a,b\n1,2\n3\n");
  RTW_EXPECT_THROWS_MESSAGE(ReadCsv(bad_count), std::exception,
                            testing::Exactly(bad_count + ":3:1: expected 2 fields (as the header), found 1"));
  const std::string text = WriteTemp("text.csv", "a,b\n1,x1\n");
  const CsvTable t = ReadCsv(text);
  RTW_EXPECT_THROWS_MESSAGE(t.Number(t.rows[0], 1), std::exception,
                            testing::Exactly(text + ":2:3: column 'b': expected a number, got 'x1'"));
  const std::string nan = WriteTemp("nan.csv", "a,b\n1,nan\n");
  const CsvTable tn = ReadCsv(nan);
  RTW_EXPECT_THROWS_MESSAGE(tn.Number(tn.rows[0], 1), std::exception,
                            testing::Exactly(nan + ":2:3: column 'b': NaN is not allowed"));
  RTW_EXPECT_THROWS_MESSAGE(t.RequireColumn("z"), std::exception,
                            testing::Exactly(text + ":1: missing column 'z' (header is 'a,b')"));
  RTW_EXPECT_THROWS_MESSAGE(ReadCsv("/nonexistent.csv"), std::exception,
                            testing::Exactly("/nonexistent.csv: cannot open file: No such file or directory"));
  const std::string empty = WriteTemp("empty.csv", "# only a comment\n");
  RTW_EXPECT_THROWS_MESSAGE(ReadCsv(empty), std::exception,
                            testing::Exactly(empty + ": no header line (the file is empty)"));
}

// Regression: a UTF-8 BOM (Excel writes one) used to make the first column
// 'x' unfindable ("\xEF\xBB\xBFx"); duplicate columns were first-wins.
TEST(CsvTest, ByteOrderMarkIsSkipped) {
  const std::string path = WriteTemp("bom.csv", "\xEF\xBB\xBFx,y\r\n1,2\r\n");
  const CsvTable t = ReadCsv(path);
  EXPECT_EQ(t.RequireColumn("x"), 0);
  EXPECT_EQ(t.header_line, 1);
}

TEST(CsvTest, DuplicateColumnsAreRejected) {
  const std::string path = WriteTemp("dup.csv", "t,x,y,x\n1,2,3,4\n");
  RTW_EXPECT_THROWS_MESSAGE(ReadCsv(path), std::exception,
                            testing::Exactly(path + ":1:7: duplicate column 'x' in the header (first at column 3)"));
}

TEST(CsvTest, OnlyDecimalNumbers) {
  const std::string path = WriteTemp("hex.csv", "a,b,c,d,e\n0x1p3,inf,1e999,-Infinity,1e-400\n");
  const CsvTable t = ReadCsv(path);
  RTW_EXPECT_THROWS_MESSAGE(t.Number(t.rows[0], 0), std::exception,
                            testing::Exactly(path + ":2:1: column 'a': expected a number, got '0x1p3'"));
  RTW_EXPECT_THROWS_MESSAGE(t.Number(t.rows[0], 1), std::exception,
                            testing::Exactly(path + ":2:7: column 'b': number out of range: 'inf'"));
  RTW_EXPECT_THROWS_MESSAGE(t.Number(t.rows[0], 2), std::exception,
                            testing::Exactly(path + ":2:11: column 'c': number out of range: '1e999'"));
  RTW_EXPECT_THROWS_MESSAGE(t.Number(t.rows[0], 3), std::exception,
                            testing::RegexQuote("out of range"));
  EXPECT_EQ(t.Number(t.rows[0], 4), 0.0);  // underflow is zero, not an error
  double x = 0;
  EXPECT_TRUE(ParseDecimal("-1.5e+3", &x));
  EXPECT_EQ(x, -1500.0);
  EXPECT_FALSE(ParseDecimal(" 1", &x));
  EXPECT_FALSE(ParseDecimal("e", &x));
}

TEST(CsvTest, BadFieldIsQuotedShort) {
  const std::string path = WriteTemp("huge_field.csv", "a\n" + std::string(10 << 20, 'z') + "\n");
  const CsvTable t = ReadCsv(path);
  // The value is clipped: the whole message stays short.
  RTW_EXPECT_THROWS_MESSAGE(t.Number(t.rows[0], 0), std::exception,
                            "^[\\s\\S]{0," + std::to_string(path.size() + 200) + "}$");
  RTW_EXPECT_THROWS_MESSAGE(t.Number(t.rows[0], 0), std::exception, "\\.\\.\\. \\(10485760 bytes\\)");
}

TEST(AtomicFileTest, CommitRenamesAndAbortLeavesNothing) {
  const std::string path = testing::TempPath("atomic.txt");
  const std::string tmp_prefix = std::filesystem::path(path).filename().string() + ".tmp";
  std::filesystem::remove(path);
  {
    AtomicFile f(path, nullptr);
    f.stream() << "partial";
    EXPECT_FALSE(std::filesystem::exists(path));
  }  // not committed
  EXPECT_FALSE(std::filesystem::exists(path));
  for (const auto& e : std::filesystem::directory_iterator(::testing::TempDir())) {
    EXPECT_EQ(e.path().filename().string().find(tmp_prefix), std::string::npos);
  }
  {
    AtomicFile f(path, nullptr);
    f.stream() << "done\n";
    f.Commit();
  }
  std::ifstream in(path);
  std::string s;
  std::getline(in, s);
  EXPECT_EQ(s, "done");
}

TEST(AtomicFileTest, UnwritableDirectoryThrows) {
  RTW_EXPECT_THROWS_MESSAGE(AtomicFile f("/nonexistent/dir/out.csv", nullptr), std::exception,
                            testing::Exactly("/nonexistent/dir/out.csv: cannot write: No such file or directory"));
}

}  // namespace
}  // namespace rtw
