// The plugin loader against real plugins built wrong on purpose (tests/engine/bad_plugins).
#include <calfree/engine/loader.hpp>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <string>

using calfree::ConfigError;
using calfree::PluginKind;
using calfree::engine::PluginError;
using calfree::engine::PluginRegistry;
using ::testing::MatchesRegex;

namespace {

std::string bad(const std::string& c) { return std::string(BAD_PLUGIN_ROOT) + "/" + c; }

template <typename F>
std::string error_of(F&& f) {
  try {
    f();
  } catch (const std::exception& e) {
    return e.what();
  }
  return "";
}

TEST(Loader, FindsTheBuiltInPlugins) {
  PluginRegistry dut;
  dut.load_dir(PLUGIN_DIR, true);
  const auto* mock = dut.find("mock");
  ASSERT_NE(mock, nullptr);
  EXPECT_EQ(mock->kind, PluginKind::Robot);
  EXPECT_EQ(mock->version, "1.0.0");
  EXPECT_THAT(mock->file, MatchesRegex(".*/calfree-mock.so"));
}

TEST(Loader, SameFileTwiceIsHarmless) {
  PluginRegistry dut;
  dut.load_dir(PLUGIN_DIR);
  const auto n = dut.list().size();
  dut.load_dir(PLUGIN_DIR);
  EXPECT_EQ(dut.list().size(), n);
}

TEST(Loader, MissingFile) {
  PluginRegistry dut;
  EXPECT_THAT(error_of([&] { dut.load_file(bad("none") + "/calfree-ghost.so"); }),
              MatchesRegex(".*/calfree-ghost.so: plugin file does not exist"));
  EXPECT_THAT(error_of([&] { dut.load_dir(bad("none"), true); }),
              MatchesRegex(".*/none: plugin folder does not exist"));
}

// A folder scan takes what it can: a file it cannot load is skipped with its reason (the
// warning's text), and only a config that names it fails, with that reason. Loading the file
// itself, by name, is an error at once.
std::string skipped_why(const std::string& folder, const std::string& name) {
  PluginRegistry dut;
  dut.load_dir(bad(folder));
  EXPECT_EQ(dut.skipped().size(), 1u) << folder;
  if (dut.skipped().empty()) return "";
  const auto& s = dut.skipped().front();
  EXPECT_EQ(s.name, name);
  EXPECT_EQ(dut.find(name), nullptr);
  // named by a config: an error that says where and why
  EXPECT_EQ(error_of([&] { dut.require(PluginKind::Robot, name, "cfg.yaml:2:11"); }),
            "cfg.yaml:2:11: plugin '" + name + "' cannot be used: " + s.why);
  EXPECT_THROW(dut.require(PluginKind::Robot, name, "cfg.yaml:2:11"), PluginError);
  // by its path: an error at once
  EXPECT_EQ(error_of([&] { PluginRegistry().load_file(s.file); }), s.why);
  return s.why;
}

TEST(Loader, NotASharedLibrary) {
  EXPECT_THAT(skipped_why("not_shared", "text"),
              MatchesRegex(".*/calfree-text.so: cannot load plugin: .*"));
}

TEST(Loader, NoEntryPoint) {
  EXPECT_THAT(skipped_why("no_entry", "noentry"),
              MatchesRegex(".*/calfree-noentry.so: not a calfree plugin: no entry points "
                           "'calfree_plugin_abi' and 'calfree_plugin_manifest'.*"));
}

// A plugin of ABI 6 or before has a manifest but no handshake symbol: refused before its
// manifest (whose layout was another) is called
TEST(Loader, PluginWithoutTheHandshakeIsFromAnOlderCalfree) {
  EXPECT_THAT(skipped_why("older", "older"),
              MatchesRegex(".*/calfree-older.so: built for an older calfree \\(ABI 6 or before, "
                           "no 'calfree_plugin_abi'\\): rebuild the plugin against this SDK"));
}

TEST(Loader, AbiVersionMismatch) {
  EXPECT_THAT(skipped_why("abi_version", "badabi"),
              MatchesRegex(".*/calfree-badabi.so: ABI version 999, this calfree needs " +
                           std::to_string(calfree::kAbiVersion) +
                           ": rebuild "
                           "the plugin against this SDK"));
}

TEST(Loader, HandshakeMismatch) {
  EXPECT_THAT(skipped_why("handshake", "badshake"),
              MatchesRegex(".*/calfree-badshake.so: ABI handshake mismatch: sizeof.Robot. [0-9]+ "
                           ".expected [0-9]+.: rebuild the plugin against this SDK with the same "
                           "compiler and standard library"));
}

TEST(Loader, SdkVersionMismatch) {
  EXPECT_THAT(skipped_why("sdk_version", "badsdk"),
              MatchesRegex(".*/calfree-badsdk.so: built against calfree SDK 9.1.0, this calfree "
                           "is " CALFREE_SDK_VERSION ": rebuild the plugin against this SDK"));
}

// Built with libstdc++'s old std::string ABI, the plugin needs SDK symbols that do not exist, so
// the dynamic linker refuses it before any entry point can be looked up: the handshake, read
// from the file, gives the cause instead of a mangled "undefined symbol". The name is the file's
// (its manifest cannot be read).
TEST(Loader, OtherStandardLibraryAbiIsRefusedByItsHandshake) {
  EXPECT_THAT(
      skipped_why("other_stdlib", "oldabi"),
      MatchesRegex(".*/calfree-oldabi.so: ABI handshake mismatch: _GLIBCXX_USE_CXX11_ABI 0 "
                   "\\(expected 1\\), sizeof\\(std::string\\) 8 \\(expected 32\\), .*: "
                   "rebuild the plugin against this SDK with the same compiler and standard "
                   "library"));
}

// A symbol nothing defines (a plugin linked without -z defs): the dynamic linker's message, with
// the name demangled and the mangled one in brackets, and the file named once
TEST(Loader, UndefinedSymbolIsDemangled) {
  const std::string why = skipped_why("undefined", "undefsym");
  EXPECT_THAT(why, MatchesRegex(".*/calfree-undefsym.so: cannot load plugin: undefined symbol: "
                                "calfree::test::defined_nowhere\\(int\\) "
                                "\\[_ZN7calfree4test15defined_nowhereEi\\]"));
}

// The file found later is the one blamed; naming the plugin is then an error (which of the two
// was meant?), and the first one is not used quietly.
TEST(Loader, TwoFilesClaimingOneName) {
  PluginRegistry dut;
  dut.load_dir(bad("duplicate"));
  ASSERT_NE(dut.find("twin_name"), nullptr);
  EXPECT_THAT(dut.find("twin_name")->file, MatchesRegex(".*/calfree-dup_one.so"));
  ASSERT_EQ(dut.skipped().size(), 1u);
  EXPECT_EQ(dut.skipped()[0].name, "twin_name");
  EXPECT_THAT(dut.skipped()[0].why,
              MatchesRegex(".*/calfree-dup_two.so: plugin name 'twin_name' is already taken by "
                           ".*/calfree-dup_one.so"));
  EXPECT_THAT(error_of([&] { dut.require(PluginKind::Robot, "twin_name", "cfg.yaml:2:11"); }),
              MatchesRegex("cfg.yaml:2:11: plugin 'twin_name' cannot be used: "
                           ".*/calfree-dup_two.so: plugin name 'twin_name' is already taken by "
                           ".*/calfree-dup_one.so"));
}

TEST(Loader, FactoryThrowing) {
  PluginRegistry dut;
  dut.load_dir(bad("throws"));
  const auto* p = dut.find("thrower");
  ASSERT_NE(p, nullptr);
  EXPECT_THAT(error_of([&] { dut.make_robot(*p, calfree::Params("robot")); }),
              MatchesRegex(".*/calfree-thrower.so: plugin 'thrower': factory failed: cannot open "
                           "the arm: boom"));
}

TEST(Loader, WrongKindAndUnknownName) {
  PluginRegistry dut;
  dut.load_dir(PLUGIN_DIR);
  EXPECT_THAT(error_of([&] { dut.require(PluginKind::Vision, "mock", "c.yaml:2:11"); }),
              MatchesRegex("c.yaml:2:11: plugin 'mock' is a robot plugin, not a vision plugin.*"));
  EXPECT_THAT(error_of([&] { dut.require(PluginKind::Robot, "pa11", "c.yaml:2:11"); }),
              MatchesRegex("c.yaml:2:11: no robot plugin named 'pa11' \\(available: .*mock.*\\)"));
}

}  // namespace
