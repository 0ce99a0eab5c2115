// The thread team's collectives (parallel/thread_team.hpp): reductions that give every member
// bitwise the same result, added in member order, round after round while members lag; an
// all-to-all and point-to-point messages that deliver each member's data to the right peer, round
// after round, with sizes that change between rounds; a message of the wrong size reported, not read past; and a member's exception
// ending the others' waits and reaching the caller of ThreadTeam::run; members bound one to a
// CPU where the process has exactly their CPUs.
#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <stdexcept>
#include <string>
#include <vector>

#include "core/threads.hpp"
#include "parallel/thread_team.hpp"

#if defined(__linux__)
#include <pthread.h>
#include <sched.h>
#endif

using namespace rheodem;

namespace {

// A value that names round, sender, receiver and position: a stale, misplaced or half-written
// message fails.
double tag(int round, int from, int to, int k) { return round * 1e6 + from * 1e5 + to * 1e4 + k; }

}  // namespace

TEST(ThreadTeam, ReductionsGiveEveryMemberTheSumInMemberOrder) {
  ThreadTeam team(3);
  const double value[3] = {0.1, 0.2, 0.3};
  std::vector<double> sums(3), maxima(3);
  std::vector<long> counts(3);
  team.run([&](int me) {
    double v[2] = {value[me], -value[me]};
    team.sum_in_place(me, v, 2);
    sums[me] = v[0];
    EXPECT_EQ(v[1], ((-0.1) + (-0.2)) + (-0.3));
    long c = me + 1;
    team.sum_in_place(me, &c, 1);
    counts[me] = c;
    double m = value[2 - me];
    team.max_in_place(me, &m, 1);
    maxima[me] = m;
  });
  for (int me = 0; me < 3; ++me) {
    EXPECT_EQ(sums[me], (0.1 + 0.2) + 0.3) << "member " << me;  // (0.1 + 0.2) + 0.3 != 0.1 + (0.2 + 0.3)
    EXPECT_EQ(counts[me], 6);
    EXPECT_EQ(maxima[me], 0.3);
  }
}

// The step's one reduction (Simulation::reduce_step_sums): some values summed, the rest
// maximised, in one call, every member getting the sums in member order.
TEST(ThreadTeam, SumsAndMaximaInOneCall) {
  ThreadTeam team(3);
  const double value[3] = {0.1, 0.2, 0.3}, largest_first[3] = {5.0, 1.0, 2.0};
  std::vector<std::array<double, 4>> got(3);
  team.run([&](int me) {
    double v[4] = {value[me], -value[me], largest_first[me], -largest_first[me]};
    team.sum_and_max_in_place(me, v, 2, 2);
    std::copy(v, v + 4, got[me].begin());
  });
  for (int me = 0; me < 3; ++me) {
    EXPECT_EQ(got[me][0], (0.1 + 0.2) + 0.3) << "member " << me;
    EXPECT_EQ(got[me][1], ((-0.1) + (-0.2)) + (-0.3)) << "member " << me;
    EXPECT_EQ(got[me][2], 5.0) << "member " << me;
    EXPECT_EQ(got[me][3], -1.0) << "member " << me;
  }
}

// Many reductions one after the other, a different member lagging in each round, small ones (in
// the members' slots, two calls deep) and large ones (through barriers) mixed: a value that a
// member ahead overwrote before a lagging one read it would give a wrong sum.
TEST(ThreadTeam, ReductionsRoundAfterRoundWhileMembersLag) {
  ThreadTeam team(3);
  std::vector<int> wrong(3, 0);
  team.run([&](int me) {
    for (int round = 0; round < 3000; ++round) {
      if (round % 3 == me && round % 7 == 0) {  // this member lags, a few microseconds
        volatile double x = 0;
        for (int k = 0; k < 2000; ++k) x = x + k;
      }
      const int n = round % 5 == 4 ? 20 : 1 + round % 16;
      std::vector<double> v(n);
      for (int k = 0; k < n; ++k) v[k] = tag(round, me, 0, k);
      team.sum_in_place(me, v.data(), n);
      for (int k = 0; k < n; ++k)
        wrong[me] += v[k] != (tag(round, 0, 0, k) + tag(round, 1, 0, k)) + tag(round, 2, 0, k);
      int m = round * 3 + me;
      team.max_in_place(me, &m, 1);
      wrong[me] += m != round * 3 + 2;
    }
  });
  for (int me = 0; me < 3; ++me) EXPECT_EQ(wrong[me], 0) << "member " << me;
}

TEST(ThreadTeam, AllToAllDeliversWhatEachMemberSentToEach) {
  ThreadTeam team(3);
  team.run([&](int me) {
    for (int round = 0; round < 50; ++round) {
      std::vector<std::vector<double>> send(3);
      for (int to = 0; to < 3; ++to)
        for (int k = 0; k < (round + me + 2 * to) % 7; ++k) send[to].push_back(tag(round, me, to, k));
      const Received in = team.alltoallv(me, send);
      int at = 0;
      for (int from = 0; from < 3; ++from) {
        const int n = (round + from + 2 * me) % 7;
        EXPECT_EQ(in.count[from], n);
        EXPECT_EQ(in.offset[from], at);
        for (int k = 0; k < n && k < in.count[from]; ++k)
          EXPECT_EQ(in.data[in.offset[from] + k], tag(round, from, me, k)) << "round " << round;
        at += in.count[from];
      }
    }
  });
}

TEST(ThreadTeam, MessagesReachTheirPeersRoundAfterRound) {
  ThreadTeam team(3);
  team.run([&](int me) {
    for (int round = 0; round < 400; ++round) {
      // Two messages to each peer (as the halo's wires do), sizes changing every round; none
      // to the member itself.
      auto size = [&](int from, int to, int which) { return 1 + (round * 37 + from * 101 + to * 13 + which * 7) % 300; };
      std::vector<std::vector<double>> out, in;
      std::vector<Message> sends, recvs;
      out.reserve(4);
      in.reserve(4);
      for (int peer = 0; peer < 3; ++peer)
        for (int which = 0; which < 2 && peer != me; ++which) {
          out.emplace_back(size(me, peer, which));
          for (std::size_t k = 0; k < out.back().size(); ++k) out.back()[k] = tag(round, me, peer, which * 1000 + k);
          sends.push_back({peer, out.back().data(), static_cast<int>(out.back().size()), which});
          in.emplace_back(size(peer, me, which), -1.0);
          recvs.push_back({peer, in.back().data(), static_cast<int>(in.back().size()), which});
        }
      team.messages(me, sends, recvs);
      for (const Message& m : recvs)
        for (int k = 0; k < m.count; ++k)
          ASSERT_EQ(m.data[k], tag(round, m.rank, me, m.tag * 1000 + k)) << "round " << round << ", from " << m.rank;
    }
  });
}

TEST(ThreadTeam, AMessageOfTheWrongSizeIsReported) {
  ThreadTeam team(2);
  std::string error;
  team.run([&](int me) {
    std::vector<double> out(3, 1.0), in(me == 0 ? 4 : 3);
    try {
      team.messages(me, {{1 - me, out.data(), 3, 0}}, {{1 - me, in.data(), static_cast<int>(in.size()), 0}});
    } catch (const std::logic_error& e) {
      if (me == 0) error = e.what();
    }
  });
  EXPECT_NE(error.find("member 1 sent message 0 of another size"), std::string::npos) << error;
}

TEST(ThreadTeam, ATeamOfOneNeedsNoPartner) {
  ThreadTeam team(1);
  double v = 2.5;
  team.sum_in_place(0, &v, 1);
  team.barrier(0);
  EXPECT_EQ(v, 2.5);
  EXPECT_THROW(ThreadTeam(0), std::invalid_argument);
}

TEST(ThreadTeam, AMemberThatThrowsEndsTheOthersWaitsAndItsErrorReachesTheCaller) {
  ThreadTeam team(3);
  std::vector<int> abandoned(3, 0);
  std::string error;
  try {
    team.run([&](int me) {
      if (me == 1) throw std::runtime_error("member 1 failed");
      try {
        team.barrier(me);  // would wait for ever for member 1
      } catch (const TeamAbandoned&) {
        abandoned[me] = 1;
        throw;
      }
    });
  } catch (const std::runtime_error& e) {
    error = e.what();
  }
  EXPECT_EQ(error, "member 1 failed");
  EXPECT_EQ(abandoned, (std::vector<int>{1, 0, 1}));
}

// Members are bound one to a CPU where the process may run on exactly as many CPUs as there are
// members, unless OMP_PROC_BIND is false; never with more or fewer CPUs (ThreadTeam::binding).
TEST(ThreadTeam, MembersAreBoundWhereTheProcessHasExactlyTheirCpus) {
  using V = std::vector<int>;
  EXPECT_EQ(ThreadTeam::binding({0, 1}, 2, nullptr), (V{0, 1}));
  EXPECT_EQ(ThreadTeam::binding({3, 5, 9}, 3, "true"), (V{3, 5, 9}));
  EXPECT_EQ(ThreadTeam::binding({0, 1}, 2, "false"), V{});
  EXPECT_EQ(ThreadTeam::binding({0, 1}, 2, " False "), V{});  // as the OpenMP runtime reads it
  EXPECT_EQ(ThreadTeam::binding({0, 1}, 2, "spread"), (V{0, 1}));
  EXPECT_EQ(ThreadTeam::binding({0, 1, 2, 3}, 2, nullptr), V{});  // others may run beside it
  EXPECT_EQ(ThreadTeam::binding({0, 1}, 3, nullptr), V{});         // more members than CPUs
  EXPECT_EQ(ThreadTeam::binding({0}, 1, nullptr), V{});            // one member: nothing to bind
#if defined(__linux__)
  // This thread confined to two of its CPUs (as taskset would): each member then runs on its own,
  // and the calling thread gets its two back afterwards.
  cpu_set_t before;
  ASSERT_EQ(pthread_getaffinity_np(pthread_self(), sizeof(before), &before), 0);
  V two = allowed_cpus();
  two.resize(std::min<std::size_t>(two.size(), 2));
  if (two.size() < 2) GTEST_SKIP() << "one CPU: a team of 2 is never bound";
  cpu_set_t pair;
  CPU_ZERO(&pair);
  for (int c : two) CPU_SET(c, &pair);
  ASSERT_EQ(pthread_setaffinity_np(pthread_self(), sizeof(pair), &pair), 0);
  const V cpus = ThreadTeam::cpus_to_bind(2);
  V ran_on(2, -1);
  ThreadTeam team(2);
  team.run([&](int me) {
    for (int k = 0; k < 1000 && ran_on[me] != two[me]; ++k) ran_on[me] = sched_getcpu();
  });
  cpu_set_t after;
  const int got_after = pthread_getaffinity_np(pthread_self(), sizeof(after), &after);
  pthread_setaffinity_np(pthread_self(), sizeof(before), &before);  // before any assertion can return
  ASSERT_EQ(got_after, 0);
  EXPECT_EQ(cpus, two);
  EXPECT_EQ(ran_on, two);
  EXPECT_TRUE(CPU_EQUAL(&after, &pair)) << "the calling thread was not given its CPUs back";
#endif
}
