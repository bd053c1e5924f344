// The integration tests' harness (test_env.hpp): a RESULT key that is missing or not a number
// fails the test and reads as NaN, so no bound passes without its data; signed values need both
// keys; negative and exponent values parse; printing a missing RESULT line does not throw; two
// domain reservations alive at once never get the same id, and a freed id can be taken again.
#include <gtest/gtest-spi.h>
#include <gtest/gtest.h>

#include <arpa/inet.h>
#include <netinet/in.h>
#include <sys/mman.h>
#include <sys/socket.h>

#include <cmath>

#include "test_env.hpp"

namespace airhockey {
namespace {

using testing::result_value;

const std::string kOut = "starting\nRESULT a=3 neg=-0.25 tiny=1.5e-05 big_sign=1 big=2.5 small=0.5 small_sign=0 word=abc\n";

TEST(TestEnv, PresentKeysParseWithSignAndExponent) {
  EXPECT_EQ(result_value(kOut, "a"), 3.0);
  EXPECT_EQ(result_value(kOut, "neg"), -0.25);
  EXPECT_EQ(result_value(kOut, "tiny"), 1.5e-05);
  EXPECT_EQ(result_value(kOut, "big"), 2.5) << "not big_sign's value";
  EXPECT_EQ(testing::signed_result_value(kOut, "big"), 2.5);
  EXPECT_EQ(testing::signed_result_value(kOut, "small"), -0.5);
}

TEST(TestEnv, MissingKeyFailsAndIsNaN) {
  double v = 0.0;
  EXPECT_NONFATAL_FAILURE(v = result_value(kOut, "absent"), "no absent= in a RESULT line");
  EXPECT_TRUE(std::isnan(v));
  // Every bound on it fails: the old -1 passed every upper bound.
  EXPECT_FALSE(v <= 1.0);
  EXPECT_FALSE(v >= 1.0);
  EXPECT_FALSE(v == 0.0);
  EXPECT_NONFATAL_FAILURE(v = result_value("no result here\n", "a"), "no a= in a RESULT line");
  EXPECT_TRUE(std::isnan(v));
  // A key outside the RESULT line does not count.
  EXPECT_NONFATAL_FAILURE(v = result_value("PUBLISHED a=1\n", "a"), "no a= in a RESULT line");
  EXPECT_EQ(testing::line_value("PUBLISHED failed=0 a=1\n", "PUBLISHED", "failed"), 0.0);
}

TEST(TestEnv, ValueThatIsNotANumberFails) {
  double v = 0.0;
  EXPECT_NONFATAL_FAILURE(v = result_value(kOut, "word"), "word=abc in the RESULT line is not a number");
  EXPECT_TRUE(std::isnan(v));
}

TEST(TestEnv, SignedValueFailsWhenEitherKeyIsMissing) {
  double v = 0.0;
  EXPECT_NONFATAL_FAILURE(v = testing::signed_result_value(kOut, "a"), "no a_sign=");  // magnitude only
  EXPECT_TRUE(std::isnan(v));
  EXPECT_NONFATAL_FAILURE(v = testing::signed_result_value("RESULT c_sign=1\n", "c"), "no c=");  // sign only
  EXPECT_TRUE(std::isnan(v));
  EXPECT_NONFATAL_FAILURE(v = testing::signed_result_value("RESULT d=1 d_sign=7\n", "d"), "d_sign=7");
  EXPECT_TRUE(std::isnan(v));
}

TEST(TestEnv, ResultLineNeverThrows) {
  EXPECT_EQ(testing::result_line("nothing"), "(no RESULT line in the output)\n");
  EXPECT_EQ(testing::result_line("x\nRESULT a=1\nmore\n"), "RESULT a=1\n");
  EXPECT_EQ(testing::result_line("RESULT a=1"), "RESULT a=1");
}

TEST(TestEnv, DomainReservationsAliveAtOnceDiffer) {
  const int mine = testing::unique_domain();
  ASSERT_GE(mine, 0);
  // Reservations starting where this process's did: each one skips every id held.
  const char* env = std::getenv("AIRHOCKEY_TEST_DOMAIN");
  const bool overridden = env && *env;  // then this process holds no lock
  std::set<int> ids;
  if (!overridden) ids.insert(mine);
  std::vector<testing::DomainLock> held;
  const int start = overridden ? 0 : mine - 1;
  for (int i = 0; i < 5; ++i) {
    held.push_back(testing::reserve_domain(start));
    ASSERT_GE(held.back().id, 1);
    ASSERT_LE(held.back().id, 200);
    EXPECT_TRUE(ids.insert(held.back().id).second) << "domain " << held.back().id << " given twice";
  }
  EXPECT_EQ(testing::unique_domain(), mine) << "the process keeps its domain";
  // Freed, an id can be reserved again.
  const int freed = held.back().id;
  ::close(held.back().fd);
  held.pop_back();
  const auto again = testing::reserve_domain(freed - 1);
  EXPECT_EQ(again.id, freed);
  ::close(again.fd);
  for (const auto& h : held) ::close(h.fd);
}

TEST(TestEnv, ADomainWithSocketsOfAnotherSetIsPassedOver) {
  // A free id (reserved, then released), then a UDP socket on its participant-0 unicast port, as
  // a user's set on that domain has: the next reservation starting there takes another id.
  auto probe = testing::reserve_domain(static_cast<int>(getpid() % 200));
  ASSERT_GE(probe.id, 1);
  const int id = probe.id;
  ::close(probe.fd);
  ASSERT_FALSE(testing::domain_in_use(id));
  const int sock = ::socket(AF_INET, SOCK_DGRAM, 0);
  ASSERT_GE(sock, 0);
  sockaddr_in addr{};
  addr.sin_family = AF_INET;
  addr.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  addr.sin_port = htons(static_cast<std::uint16_t>(7410 + 250 * id));
  ASSERT_EQ(::bind(sock, reinterpret_cast<sockaddr*>(&addr), sizeof addr), 0) << "port " << 7410 + 250 * id;
  EXPECT_TRUE(testing::domain_in_use(id));
  const auto other = testing::reserve_domain(id - 1);  // tries `id` first
  EXPECT_NE(other.id, id) << "a domain another set has sockets on was given to a test";
  EXPECT_GE(other.id, 1);
  ::close(other.fd);
  ::close(sock);
  EXPECT_FALSE(testing::domain_in_use(id));
}

TEST(TestEnv, ShmFilesALiveProcessMapsAreNotLeftBehind) {
  const auto before = testing::shm_files();
  const std::string name = "fastrtps_test_env_" + std::to_string(getpid());
  const std::string path = "/dev/shm/" + name;
  const int fd = ::open(path.c_str(), O_RDWR | O_CREAT, 0600);
  ASSERT_GE(fd, 0);
  ASSERT_EQ(::ftruncate(fd, 4096), 0);
  void* map = ::mmap(nullptr, 4096, PROT_READ, MAP_SHARED, fd, 0);
  ASSERT_NE(map, MAP_FAILED);
  std::ofstream(path + "_el").put('\0');
  EXPECT_TRUE(testing::shm_files_in_use().count(name));
  EXPECT_FALSE(testing::shm_files_left(before).count(name)) << "mapped by this live process";
  EXPECT_FALSE(testing::shm_files_left(before).count(name + "_el")) << "the lock file of a mapped one";
  ::munmap(map, 4096);
  ::close(fd);
  EXPECT_TRUE(testing::shm_files_left(before).count(name)) << "unmapped: left behind";
  EXPECT_TRUE(testing::shm_files_left(before).count(name + "_el"));
  std::filesystem::remove(path);
  std::filesystem::remove(path + "_el");
  EXPECT_FALSE(testing::shm_files_left(before).count(name));
}

TEST(TestEnv, PortFilesOfAnotherDomainAreNotThisTestsLeftovers) {
  const int domain = testing::unique_domain();
  const int other = domain == 201 ? 202 : 201;  // outside the test range 1..200: another run's
  const auto before = testing::shm_files();
  const std::string mine = "sem.fastrtps_port" + std::to_string(7400 + 250 * domain + 10) + "_mutex";
  const std::string theirs = "sem.fastrtps_port" + std::to_string(7400 + 250 * other + 10) + "_mutex";
  std::ofstream("/dev/shm/" + mine).put('\0');
  std::ofstream("/dev/shm/" + theirs).put('\0');
  EXPECT_EQ(testing::shm_port_of(mine), 7400 + 250 * domain + 10);
  EXPECT_EQ(testing::shm_port_of("fastrtps_1ef66dbb18a32f3d"), -1);
  const auto left = testing::shm_files_left(before);
  EXPECT_TRUE(left.count(mine)) << "a port file of this test's domain, nobody's: left behind";
  EXPECT_FALSE(left.count(theirs)) << "another domain's port file belongs to another run";
  EXPECT_TRUE(testing::shm_files_left(before, -1).count(theirs)) << "-1 counts every file";
  std::filesystem::remove("/dev/shm/" + mine);
  std::filesystem::remove("/dev/shm/" + theirs);
}

}  // namespace
}  // namespace airhockey
