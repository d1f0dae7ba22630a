// Escaping for one-line messages, plain file names, JSON text bounds.
#include <gtest/gtest.h>

#include <string>

#include "stamo/common/json_text.h"
#include "stamo/common/text.h"

using namespace stamo;

TEST(EscapeForMessage, ControlCharactersAreEscapedAndLongInputIsCut) {
  EXPECT_EQ(escape_for_message("plain name"), "plain name");
  EXPECT_EQ(escape_for_message(std::string("a\nb\x01\x7f\\", 6)), "a\\nb\\x01\\x7f\\\\");
  EXPECT_EQ(escape_for_message(std::string("n\0l", 3)), "n\\x00l");
  const std::string out = escape_for_message(std::string(1000000, 'x'), 50);
  EXPECT_EQ(out, std::string(50, 'x') + "...(1000000 bytes)");
  EXPECT_EQ(escape_for_message("h\xc3\xa9llo"), "h\xc3\xa9llo") << "UTF-8 is kept";
}

TEST(PlainFileName, OnlyNamesInsideTheFolderPass) {
  for (const char* ok : {"encoder.pt", "head_linear.0123456789ab.json", ".hidden", "a b"})
    EXPECT_EQ(plain_file_name_problem(ok), "") << ok;
  for (const std::string& bad : {std::string(""), std::string("."), std::string(".."), std::string("../x"),
                                std::string("/etc/passwd"), std::string("a/b"), std::string("a\\b"),
                                std::string("a\nb"), std::string("a\0b", 3), std::string(256, 'n')})
    EXPECT_NE(plain_file_name_problem(bad), "") << escape_for_message(bad);
}

TEST(CheckJsonText, RefusesTooLongOrTooDeepTextBeforeParsing) {
  const JsonTextLimits lim{100, 4};
  EXPECT_NO_THROW(check_json_text(R"({"a": [[1, 2], {"b": [3]}]})", lim, "x"));
  EXPECT_NO_THROW(check_json_text(R"({"s": "[[[[[[[[[[\"]]]]"})", lim, "x")) << "brackets inside strings";
  try {
    check_json_text(std::string(101, ' '), lim, "m.json", "manifest");
    FAIL();
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("m.json: manifest has 101 bytes"), std::string::npos) << e.what();
  }
  try {
    check_json_text("[[[[[1]]]]]", lim, "m.json");
    FAIL();
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("deeper than the limit 4"), std::string::npos) << e.what();
  }
}
