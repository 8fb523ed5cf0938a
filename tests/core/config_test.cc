#include "lhmap/core/config.h"

#include <gtest/gtest.h>

#include <filesystem>

#include "test_util.h"

namespace lhmap {
namespace {

struct DemoOptions {
  double scale_px = 2.0;
  int iterations = 10;
  bool verbose = false;
  std::string mode = "hybrid";
  std::vector<double> ranges = {2.0, 1.0, 0.6};

  template <typename Visitor>
  void VisitFields(Visitor& v) {
    v("scale_px", scale_px);
    v("iterations", iterations);
    v("verbose", verbose);
    v("mode", mode);
    v("ranges", ranges);
  }
  void Check() const {
    CheckPositive("scale_px", scale_px);
    CheckInRange("iterations", iterations, 1, 100);
    CheckOneOf("mode", mode, {"mlp", "ceres", "hybrid"});
  }
};

std::string ErrorOf(const std::function<void()>& f) {
  try {
    f();
  } catch (const ConfigError& e) {
    return e.what();
  }
  return "no error";
}

TEST(Config, AbsentKeysKeepDefaults) {
  Config config = Config::FromString("demo:\n  iterations: 20\n", "a.yaml");
  DemoOptions o;
  config.Load("demo", &o);
  EXPECT_EQ(o.iterations, 20);
  EXPECT_EQ(o.scale_px, 2.0);
  EXPECT_EQ(o.mode, "hybrid");
  DemoOptions other;
  Config().Load("demo", &other);
  EXPECT_TRUE(OptionsEqual(other, DemoOptions()));
}

TEST(Config, UnknownKeyNamesFileLineAndKey) {
  Config config = Config::FromString("demo:\n  iterations: 20\n  scale: 3\n", "a.yaml");
  DemoOptions o;
  const std::string e = ErrorOf([&] { config.Load("demo", &o); });
  EXPECT_NE(e.find("a.yaml:3: unknown key 'demo.scale'"), std::string::npos) << e;
  EXPECT_NE(e.find("scale_px"), std::string::npos) << e;  // lists the known keys
}

TEST(Config, UnknownSectionIsAnError) {
  Config config = Config::FromString("demo: {}\ndemos: {iterations: 3}\n", "b.yaml");
  DemoOptions o;
  config.Load("demo", &o);
  const std::string e = ErrorOf([&] { config.RejectUnusedSections(); });
  EXPECT_NE(e.find("b.yaml:2: unknown section 'demos'"), std::string::npos) << e;
}

TEST(Config, AListOrMapAsAKeyIsAnError) {
  // Found by fuzz_config: YAML allows complex keys ("? [a, b]"), which used to escape as a
  // yaml-cpp exception.
  Config sections = Config::FromString("demo: {}\n? [a, b]\n: 1\n", "c.yaml");
  DemoOptions o;
  sections.Load("demo", &o);
  std::string e = ErrorOf([&] { sections.RejectUnusedSections(); });
  EXPECT_NE(e.find("c.yaml:2: expected a plain key name, got a list"), std::string::npos) << e;
  Config keys = Config::FromString("demo:\n  ? {x: 1}\n  : 2\n", "d.yaml");
  e = ErrorOf([&] { keys.Load("demo", &o); });
  EXPECT_NE(e.find("d.yaml:2: expected a plain key name, got a map"), std::string::npos) << e;
}

TEST(Config, WrongTypeAndOutOfRangeNameTheKey) {
  DemoOptions o;
  std::string e = ErrorOf(
      [&] { Config::FromString("demo:\n  iterations: many\n", "c.yaml").Load("demo", &o); });
  EXPECT_NE(e.find("c.yaml:2: key 'demo.iterations': expected an integer, got 'many'"),
            std::string::npos)
      << e;
  e = ErrorOf([&] { Config::FromString("demo: {iterations: 1000}", "c.yaml").Load("demo", &o); });
  EXPECT_NE(e.find("c.yaml: demo.iterations must be in [1, 100], got 1000"), std::string::npos)
      << e;
  e = ErrorOf([&] { Config::FromString("demo: {mode: fast}", "c.yaml").Load("demo", &o); });
  EXPECT_NE(e.find("demo.mode must be one of {mlp, ceres, hybrid}, got 'fast'"), std::string::npos)
      << e;
  e = ErrorOf([&] { Config::FromString("demo: {scale_px: .nan}", "c.yaml").Load("demo", &o); });
  EXPECT_NE(e.find("expected a number"), std::string::npos) << e;
  e = ErrorOf([&] { Config::FromString("demo: [1, 2]", "c.yaml").Load("demo", &o); });
  EXPECT_NE(e.find("section 'demo' must be a map"), std::string::npos) << e;
}

// Options whose Check() names its keys with the section already (as LocalizerOptions and
// EdgeAlignOptions do): the error names the key once.
struct PrefixedOptions {
  int limit = 1;
  template <typename Visitor>
  void VisitFields(Visitor& v) {
    v("limit", limit);
  }
  void Check() const { CheckInRange("prefixed.limit", limit, 1, 5); }
};

TEST(Config, ACheckThatNamesTheSectionIsNotPrefixedTwice) {
  PrefixedOptions o;
  const std::string e =
      ErrorOf([&] { Config::FromString("prefixed: {limit: 9}", "p.yaml").Load("prefixed", &o); });
  EXPECT_NE(e.find("p.yaml: prefixed.limit must be in [1, 5], got 9"), std::string::npos) << e;
  EXPECT_EQ(e.find("prefixed.prefixed"), std::string::npos) << e;
}

TEST(Config, MalformedYamlAndMissingFile) {
  std::string e = ErrorOf([] { Config::FromString("demo: {a: [1, 2}\n", "d.yaml"); });
  EXPECT_NE(e.find("d.yaml:1: not valid YAML"), std::string::npos) << e;
  e = ErrorOf([] { Config::FromFile("/nonexistent/e.yaml"); });
  EXPECT_NE(e.find("/nonexistent/e.yaml: config file not found"), std::string::npos) << e;
  e = ErrorOf([] { Config::FromString("- 1\n- 2\n", "f.yaml"); });
  EXPECT_NE(e.find("must be a map of sections"), std::string::npos) << e;
}

// A file that includes others (`include:`): their sections merge key by key, the later include
// and then the including file winning; paths are relative to the including file; lists replace.
TEST(ConfigInclude, IncludedSectionsMergeKeyByKeyAndTheIncludingFileWins) {
  test::TempDir dir;
  std::filesystem::create_directories(dir / "sub");
  test::WriteText(dir / "base.yaml",
                  "demo: {iterations: 20, scale_px: 3.0, ranges: [5.0, 4.0]}\n"
                  "other: {iterations: 7}\n");
  test::WriteText(dir / "more.yaml", "demo: {scale_px: 4.0, mode: ceres}\n");
  test::WriteText(dir / "sub/top.yaml",
                  "include: [../base.yaml, ../more.yaml]\n"
                  "demo:\n  mode: mlp\n  ranges: [1.0]\n");
  Config config = Config::FromFile(dir / "sub/top.yaml");
  DemoOptions demo, other;
  config.Load("demo", &demo);
  config.Load("other", &other);
  config.RejectUnusedSections();
  EXPECT_EQ(demo.iterations, 20);                      // from base.yaml alone
  EXPECT_EQ(demo.scale_px, 4.0);                       // more.yaml over base.yaml
  EXPECT_EQ(demo.mode, "mlp");                         // the including file over both
  EXPECT_EQ(demo.ranges, std::vector<double>({1.0}));  // a list replaces, it is not appended
  EXPECT_EQ(other.iterations, 7);                      // a section only an include has
  EXPECT_EQ(config.ToYaml().find("include"), std::string::npos);  // the effective config
  // Includes nest, and a single name needs no list.
  test::WriteText(dir / "outer.yaml", "include: sub/top.yaml\ndemo: {iterations: 30}\n");
  DemoOptions outer;
  Config::FromFile(dir / "outer.yaml").Load("demo", &outer);
  EXPECT_EQ(outer.iterations, 30);
  EXPECT_EQ(outer.scale_px, 4.0);
  EXPECT_EQ(outer.mode, "mlp");
}

TEST(ConfigInclude, AnErrorNamesTheFileItsKeyCameFrom) {
  test::TempDir dir;
  const std::string top = dir / "top.yaml", base = dir / "base.yaml";
  test::WriteText(base, "demo:\n  iterations: many\n  scale: 3\n");
  test::WriteText(top, "include: base.yaml\ndemo:\n  mode: mlp\n");
  DemoOptions o;
  std::string e = ErrorOf([&] { Config::FromFile(top).Load("demo", &o); });
  EXPECT_NE(e.find(base + ":2: key 'demo.iterations': expected an integer"), std::string::npos)
      << e;
  // The including file's own key over the bad one is fine; the unknown key is still base.yaml's.
  test::WriteText(top, "include: base.yaml\ndemo:\n  iterations: 5\n");
  e = ErrorOf([&] { Config::FromFile(top).Load("demo", &o); });
  EXPECT_NE(e.find(base + ":3: unknown key 'demo.scale'"), std::string::npos) << e;
  // A value out of range, and an unknown section, from the include.
  test::WriteText(base, "demo: {iterations: 1000}\ndemos: {}\n");
  test::WriteText(top, "include: base.yaml\ndemo: {mode: mlp}\n");
  e = ErrorOf([&] { Config::FromFile(top).Load("demo", &o); });
  EXPECT_NE(e.find(base + ": demo.iterations must be in [1, 100], got 1000"), std::string::npos)
      << e;
  Config config = Config::FromFile(top);
  config.ApplyOverride("demo.iterations=3");
  config.Load("demo", &o);
  EXPECT_EQ(o.iterations, 3);
  e = ErrorOf([&] { config.RejectUnusedSections(); });
  EXPECT_NE(e.find(base + ":2: unknown section 'demos'"), std::string::npos) << e;
  // A key the including file sets itself is named there.
  test::WriteText(top, "include: base.yaml\ndemo: {iterations: 0}\n");
  e = ErrorOf([&] { Config::FromFile(top).Load("demo", &o); });
  EXPECT_NE(e.find(top + ": demo.iterations must be in [1, 100], got 0"), std::string::npos) << e;
}

TEST(ConfigInclude, BadIncludesAreClearErrors) {
  test::TempDir dir;
  const std::string a = dir / "a.yaml", b = dir / "b.yaml";
  test::WriteText(a, "include: missing.yaml\n");
  std::string e = ErrorOf([&] { Config::FromFile(a); });
  EXPECT_NE(e.find(dir / "missing.yaml: config file not found (included by " + a + ")"),
            std::string::npos)
      << e;
  test::WriteText(a, "include: b.yaml\ndemo: {}\n");
  test::WriteText(b, "include: [a.yaml]\n");
  e = ErrorOf([&] { Config::FromFile(a); });
  EXPECT_NE(e.find("config files include each other: " + a + " -> " + b + " -> " + a),
            std::string::npos)
      << e;
  test::WriteText(a, "demo: {}\ninclude: {file: b.yaml}\n");
  e = ErrorOf([&] { Config::FromFile(a); });
  EXPECT_NE(e.find(a + ":2: include: expected a config file's name"), std::string::npos) << e;
  test::WriteText(a, "include: [b.yaml, [c.yaml]]\n");
  e = ErrorOf([&] { Config::FromFile(a); });
  EXPECT_NE(e.find(a + ":1: include: expected a config file's name, got a list"), std::string::npos)
      << e;
  test::WriteText(b, "demo: {a: [1, 2}\n");
  test::WriteText(a, "include: b.yaml\n");
  e = ErrorOf([&] { Config::FromFile(a); });
  EXPECT_NE(e.find(b + ":1: not valid YAML"), std::string::npos) << e;
  e = ErrorOf([] { Config::FromString("include: b.yaml\n", "s.yaml"); });
  EXPECT_NE(e.find("s.yaml:1: include: only a config file"), std::string::npos) << e;
}

TEST(Config, SetOverridesWinAndCreateSections) {
  Config config = Config::FromString("demo: {iterations: 20}\n", "a.yaml");
  config.ApplyOverrides(
      {"demo.iterations=30", "demo.mode=mlp", "demo.ranges=[5, 6]", "outer.inner.verbose=true"});
  DemoOptions o, nested;
  config.Load("demo", &o);
  config.Load("outer.inner", &nested);
  config.RejectUnusedSections();
  EXPECT_EQ(o.iterations, 30);
  EXPECT_EQ(o.mode, "mlp");
  EXPECT_EQ(o.ranges, (std::vector<double>{5, 6}));
  EXPECT_TRUE(nested.verbose);
  EXPECT_NE(
      ErrorOf([&] { config.ApplyOverride("iterations=3"); }).find("expected section.key=value"),
      std::string::npos);
  EXPECT_NE(ErrorOf([&] { config.ApplyOverride("demo.iterations"); }).find("expected section.key"),
            std::string::npos);
  EXPECT_NE(ErrorOf([&] { config.ApplyOverride("demo.ranges=[1,"); }).find("not valid YAML"),
            std::string::npos);
}

TEST(Config, SaveThenLoadGivesEqualOptions) {
  test::TempDir dir;
  DemoOptions o;
  o.scale_px = 0.1 + 0.2;  // not exactly representable in short decimal form
  o.iterations = 42;
  o.verbose = true;
  o.mode = "ceres";
  o.ranges = {1.0 / 3.0, 2.5};
  Config out;
  out.Store("demo", o);
  out.Store("deep.nested", o);
  out.Save(dir / "saved.yaml");
  Config in = Config::FromFile(dir / "saved.yaml");
  DemoOptions back, deep;
  in.Load("demo", &back);
  in.Load("deep.nested", &deep);
  in.RejectUnusedSections();
  EXPECT_TRUE(OptionsEqual(back, o));
  EXPECT_TRUE(OptionsEqual(deep, o));
  back.iterations = 41;
  EXPECT_FALSE(OptionsEqual(back, o));
}

TEST(Config, FormatDoubleIsShortAndExact) {
  EXPECT_EQ(config_internal::FormatDouble(0.1), "0.1");
  EXPECT_EQ(config_internal::FormatDouble(2.0), "2");
  const double tricky = 0.1 + 0.2;
  EXPECT_EQ(std::strtod(config_internal::FormatDouble(tricky).c_str(), nullptr), tricky);
}

}  // namespace
}  // namespace lhmap
