#include "gannet/web/static_files.hpp"

#include <gtest/gtest.h>

#include <fstream>

#include "web_fixture.hpp"

namespace gannet::web {
namespace {

using test::TempDir;
namespace fs = std::filesystem;

class StaticFilesTest : public ::testing::Test {
 protected:
  void SetUp() override {
    fs::create_directories(dir / "ui" / "assets");
    std::ofstream(dir / "ui" / "index.html") << "<!doctype html><title>gannet</title>";
    std::ofstream(dir / "ui" / "assets" / "app.js") << "console.log(1)";
    std::ofstream(dir / "ui" / "assets" / "style.CSS") << "body{}";
    std::ofstream(dir / "secret.txt") << "do not serve";
    fs::create_symlink(dir / "secret.txt", dir / "ui" / "leak.txt");
    fs::create_directory_symlink(dir.path(), dir / "ui" / "up");
  }
  TempDir dir;
  StaticFiles files{dir / "ui"};
};

TEST_F(StaticFilesTest, ServesIndexForTheRootAndDirectories) {
  EXPECT_EQ(files.resolve("/"), fs::canonical(dir / "ui" / "index.html"));
  const auto r = files.serve("/");
  EXPECT_EQ(r.status, 200u);
  EXPECT_EQ(r.content_type, "text/html; charset=utf-8");
  EXPECT_NE(r.body.find("gannet"), std::string::npos);
}

TEST_F(StaticFilesTest, ServesFilesWithTheirMimeType) {
  EXPECT_EQ(files.serve("/assets/app.js").content_type, "text/javascript; charset=utf-8");
  EXPECT_EQ(files.serve("/assets/style.CSS").content_type, "text/css; charset=utf-8");
  EXPECT_EQ(mime_type("logo.svg"), "image/svg+xml");
  EXPECT_EQ(mime_type("blob"), "application/octet-stream");
}

TEST_F(StaticFilesTest, RefusesParentSegmentsPlainOrEncoded) {
  for (const char* p : {"/../secret.txt", "/assets/../../secret.txt", "/%2e%2e/secret.txt", "/%2E%2E/secret.txt",
                        "/assets/..%2f..%2fsecret.txt", "/assets/%2e%2e%2f%2e%2e%2fsecret.txt", "/./index.html",
                        "/assets\\..\\..\\secret.txt", "/%00index.html", "//etc/passwd", "/index.html%"}) {
    EXPECT_FALSE(files.resolve(p).has_value()) << p;
    EXPECT_EQ(files.serve(p).status, 404u) << p;
  }
}

TEST_F(StaticFilesTest, RefusesSymlinksLeadingOutOfTheRoot) {
  EXPECT_FALSE(files.resolve("/leak.txt").has_value());
  EXPECT_FALSE(files.resolve("/up/secret.txt").has_value());
}

TEST_F(StaticFilesTest, MissingFileOrRootIs404) {
  EXPECT_EQ(files.serve("/nope.js").status, 404u);
  StaticFiles none(dir / "absent");
  EXPECT_EQ(none.serve("/").status, 404u);
}

}  // namespace
}  // namespace gannet::web
