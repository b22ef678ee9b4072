// The engine's thread team, apart from the physics (internal to the engine): it owns the split
// of the particles into one contiguous block per thread, its rebalancing to the measured speed
// of each thread, the shadow copies that boundary rows read, the hand-over of contacts between
// threads, and the protocol that lets each thread run the steps of a parallel region at its own
// pace (docs/physics.md, "Determinism"). It runs passes that it knows nothing about: the
// `Passes` type of run() (engine/simulation.cpp has the DEM's) says what each pass computes.
//
// Each thread owns one contiguous block for the whole step, so that what it writes is what it
// reads next (measured: interleaved chunks made two threads slower than one, and even blocks that
// differ between the passes of a step cost 10 % at two threads). The blocks split a per-row work
// estimate in the proportions share_, which rebalance() moves towards the measured speed of each
// thread (a shared host's cores do not run alike). Only the split changes, never the arithmetic
// of a row or its order: results do not depend on it.
#pragma once

#include <omp.h>
#include <sched.h>
#include <xmmintrin.h>

#include <algorithm>
#include <array>
#include <atomic>
#include <cstdint>
#include <cstring>
#include <map>
#include <memory>
#include <utility>
#include <vector>

namespace segwave::detail {

// Spins (then yields, when there are more threads than cores) until ready() holds; returns
// the seconds waited.
template <class Ready>
double wait_until(Ready ready) {
  if (ready()) return 0.0;
  const double t0 = omp_get_wtime();
  for (int spin = 0; !ready(); ++spin) {
    if (spin < 4096) {
      _mm_pause();
    } else {
      sched_yield();
    }
  }
  return omp_get_wtime() - t0;
}

// A thread's place in the team for one step, as the passes see it.
struct Block {
  int t = 0, team = 1;      // this thread, the team's size
  int first = 0, last = 0;  // its rows [first, last)
  int boundary = 0;         // rows from here on may have partners in later threads' blocks
  int32_t partner_end = 0;  // a partner >= this belongs to a later thread
  bool shadowed = false;    // the boundary rows read their partners from the shadow copies
  int64_t step = 0;         // the step within the region (0 .. m - 1)
};

// One thread's hand-over to later threads: entries of a slot and kHandOverWidth values.
inline constexpr int kHandOverWidth = 6;
struct HandOver {
  std::vector<int32_t> slot;
  std::vector<double> value;  // kHandOverWidth per entry
  int64_t count = 0;
  void reserve(std::size_t room) {
    if (slot.size() < room) {
      slot.resize(room);
      value.resize(kHandOverWidth * room);
    }
  }
};

// kShadowed arrays of 3 doubles per row are shadowed (the DEM's x, v, w). Report: what each thread
// tells the team after each step; Report::add combines two, the same whatever the order.
template <class Report, int kShadowed = 3>
class BlockScheduler {
 public:
  using Sources = std::array<const double*, kShadowed>;

  enum class Stop { done, stopped };
  struct Result {
    int64_t completed = 0;  // steps completed
    Stop stop = Stop::done;
    Report final;           // with Stop::done: the team's report after the last step
    double open_seconds = 0.0, pair_seconds = 0.0;  // thread 0's books
  };

  // A team of `threads`: one it had before takes up the split it had measured, a new one an
  // even split.
  void set_team(int threads) {
    if (static_cast<int>(share_.size()) == threads) return;
    if (!share_.empty()) kept_shares_[static_cast<int>(share_.size())] = share_;
    const auto kept = kept_shares_.find(threads);
    share_ = kept != kept_shares_.end() ? kept->second : std::vector<double>(threads, 1.0 / threads);
    load_.assign(threads, ThreadLoad{});
    balance_steps_ = 0;
  }
  int team() const { return static_cast<int>(share_.size()); }

  // The rows at a neighbour-list build: work[i], the estimated work of row i; reach[i], the
  // largest partner index of rows 0 .. i (-1 if none).
  void set_rows(std::vector<int64_t> work_prefix, std::vector<int32_t> reach) {
    work_prefix_ = std::move(work_prefix);
    reach_ = std::move(reach);
    const std::size_t n = reach_.size();
    for (auto& s : shadow_) s.resize(3 * n);
  }

  // Thread t's rows in a team of `team` (the measured split when share_ has that size).
  std::pair<int, int> rows_of(int t, int team) const {
    const double total = static_cast<double>(work_prefix_.back());
    const auto start = [&](int k) {
      if (k >= team) return static_cast<int>(work_prefix_.size()) - 1;
      double before = 0.0;
      if (static_cast<int>(share_.size()) == team) {
        for (int m = 0; m < k; ++m) before += share_[m];
      } else {
        before = static_cast<double>(k) / team;
      }
      const auto target = static_cast<int64_t>(total * before);
      return static_cast<int>(std::lower_bound(work_prefix_.begin(), work_prefix_.end(), target) -
                              work_prefix_.begin());
    };
    return {start(t), start(t + 1)};
  }

  // Rows of [first, last) from which partners may lie beyond `last` (reach_ is a running maximum).
  int boundary_row(int first, int last, bool last_thread) const {
    if (last_thread) return last;
    return static_cast<int>(std::lower_bound(reach_.begin() + first, reach_.begin() + last, last) - reach_.begin());
  }

  const double* shadow(int a) const { return shadow_[a].data(); }

  // Thread t's shadow copies: the front of its block, which earlier threads' boundary rows read,
  // and the partners of its own boundary rows that lie in its block. Only with the measured
  // split (share_ sized to the team), the one the passes then use.
  void publish_shadow(int t, int team, const Sources& src) {
    if (team < 2 || static_cast<int>(share_.size()) != team) return;
    const auto [first, last] = rows_of(t, team);
    const auto copy = [&](int lo, int hi) {
      if (lo >= hi) return;
      const auto from = static_cast<std::size_t>(lo), to = static_cast<std::size_t>(hi);
      for (int a = 0; a < kShadowed; ++a)
        std::memcpy(&shadow_[a][3 * from], src[a] + 3 * from, 3 * (to - from) * sizeof(double));
    };
    const int front_end = first > 0 ? std::min(last, reach_[first - 1] + 1) : first;
    const int boundary = boundary_row(first, last, t + 1 == team);
    if (front_end >= boundary) {
      copy(first, last);
    } else {
      copy(first, front_end);
      copy(boundary, last);
    }
  }
  void publish_shadow_all(const Sources& src) {
    for (int t = 0; t < team(); ++t) publish_shadow(t, team(), src);
  }

  // Moves the shares half-way towards those that would have balanced the last interval (and
  // never below a tenth of an even share, so a thread stalled once by the host is not starved).
  void rebalance(const Sources& src) {
    if (share_.size() == load_.size() && share_.size() >= 2) {
      std::vector<double> rate(share_.size());
      double sum = 0.0;
      bool measured = true;
      for (std::size_t t = 0; t < share_.size(); ++t) {
        measured = measured && load_[t].busy > 0.0 && load_[t].work > 0.0;
        rate[t] = measured ? load_[t].work / load_[t].busy : 0.0;
        sum += rate[t];
      }
      if (measured && sum > 0.0) {
        const double floor_share = 0.1 / static_cast<double>(share_.size());
        double norm = 0.0;
        for (std::size_t t = 0; t < share_.size(); ++t) {
          share_[t] = std::max(floor_share, 0.5 * share_[t] + 0.5 * rate[t] / sum);
          norm += share_[t];
        }
        for (double& x : share_) x /= norm;
        publish_shadow_all(src);  // the blocks moved
      }
    }
    for (ThreadLoad& l : load_) l = ThreadLoad{};
  }

  // Up to m steps of `passes` in one parallel region of `threads`, each thread on its block at
  // its own pace; no barrier separates the steps. The threads wait for one another only where
  // data pass between them:
  //  - before its boundary rows, a thread waits until the later threads have arrived at this
  //    step (moved their particles, written their shadow copies);
  //  - before taking an earlier thread's hand-over, until that thread has published it;
  //  - before it changes the state, until every thread has arrived: their reports of the last
  //    step decide, the same way in every thread (passes.decide), whether to go on.
  // `open_first`: the region starts with passes.open (else the state is opened already);
  // `moves`: each step ends with passes.open for the next (else the passes only evaluate, m = 1).
  //
  // Passes provides, each called by every thread for its block:
  //   void open(const Block&, Report&)      the opening update (before a step's evaluation);
  //   std::size_t begin(const Block&)       a step's start; returns the hand-over room it needs;
  //   void interior(const Block&, int chunk, int chunks)   the rows before the boundary, in
  //                                         chunks, while the scheduler prefetches what the
  //                                         boundary rows will need;
  //   void boundary(const Block&, Report&, HandOver&)      the boundary rows, which may hand
  //                                         entries to later threads (setting its count);
  //   void rest(const Block&, Report&, HandOver&)  the rest of the block (hands nothing over:
  //                                         its rows' partners are all below partner_end);
  //   void receive(const Block&, const HandOver&)  an earlier thread's hand-over (latest first);
  //   bool decide(const Block&, const Report&)     go on with this step, from the team's report
  //                                         of the step before (false: stop here, the same in
  //                                         every thread);
  //   void finish(const Block&, Report&)    the block's update.
  template <class Passes>
  Result run(int64_t m, int threads, bool open_first, bool moves, Passes& passes, const Sources& src) {
    const int nt = threads;
    if (handover_.size() < static_cast<std::size_t>(nt)) handover_.resize(nt);
    if (sync_size_ < nt) {
      published_ = std::make_unique<Published[]>(nt);
      arrival_ = std::make_unique<Arrival[]>(nt);
      sync_size_ = nt;
    }
    // Epochs: arrival e0 + k means "ready for step k"; hand-over e0 + k is step k's.
    const int64_t e0 = epoch_;
    epoch_ += m + 1;
    const int balance_start = balance_steps_;
    Result result;
    result.completed = m;
#pragma omp parallel num_threads(nt)
    {
      const int t = omp_get_thread_num(), team = omp_get_num_threads();
      const auto post = [&](int64_t e, const Report& r) {
        arrival_[t].report[e & 1] = r;
        arrival_[t].epoch.store(e, std::memory_order_release);
      };
      const auto arrived = [&](int u, int64_t e) { return arrival_[u].epoch.load(std::memory_order_acquire) >= e; };
      const auto combine = [&](int64_t e) {
        Report r;
        for (int u = 0; u < team; ++u) r.add(arrival_[u].report[e & 1]);
        return r;
      };
      const auto block_of = [&](int64_t k) {
        Block b;
        b.t = t;
        b.team = team;
        std::tie(b.first, b.last) = rows_of(t, team);
        b.partner_end = t + 1 < team ? b.last : static_cast<int32_t>(work_prefix_.size() - 1);
        b.boundary = boundary_row(b.first, b.last, t + 1 == team);
        b.shadowed = team > 1 && static_cast<int>(share_.size()) == team;
        b.step = k;
        return b;
      };
      double my_open = 0.0, my_pairs = 0.0;
      {
        const double t_start = omp_get_wtime();
        const Block b = block_of(0);
        Report r;
        if (open_first) {
          passes.open(b, r);
          publish_shadow(t, team, src);
        }
        const double busy = omp_get_wtime() - t_start;
        my_open += busy;
        record_load(t, b, busy);
        post(e0, r);
      }
      for (int64_t k = 0; k < m; ++k) {
        const int64_t e = e0 + k;
        const double t_start = omp_get_wtime();
        const Block b = block_of(k);
        HandOver& mine = handover_[t];
        mine.reserve(passes.begin(b));
        double waited = 0.0;
        // (0) The rows before the boundary need only this block. While they run, the lines that
        // the boundary rows need from other cores are prefetched, once the next thread has
        // arrived: its shadow copies, and this thread's hand-over buffers, which the later
        // threads read last step.
        {
          struct Stream {
            const char* base;
            std::size_t bytes;
            bool write;
          } streams[kShadowed + 2];
          int n_streams = 0;
          if (b.boundary < b.last && b.shadowed) {
            const int next_first = b.last, next_last = rows_of(t + 1, team).second;
            const int front_end = std::min(next_last, reach_[next_first - 1] + 1);
            if (front_end > next_first) {
              const std::size_t off = 3 * static_cast<std::size_t>(next_first);
              const std::size_t len = 3 * static_cast<std::size_t>(front_end - next_first) * sizeof(double);
              for (int a = 0; a < kShadowed; ++a)
                streams[n_streams++] = {reinterpret_cast<const char*>(shadow_[a].data() + off), len, false};
            }
            const auto expect = static_cast<std::size_t>(
                std::min<int64_t>(mine.count + 64, static_cast<int64_t>(mine.slot.size())));
            streams[n_streams++] = {reinterpret_cast<const char*>(mine.slot.data()), expect * sizeof(int32_t), true};
            streams[n_streams++] = {reinterpret_cast<const char*>(mine.value.data()),
                                    kHandOverWidth * expect * sizeof(double), true};
          }
          constexpr int kChunks = 32;
          int fetched = 0;  // chunks of the streams prefetched so far
          for (int chunk = 0; chunk < kChunks; ++chunk) {
            passes.interior(b, chunk, kChunks);
            if (n_streams == 0 || fetched > chunk || !arrived(t + 1, e)) continue;
            for (int q = 0; q < n_streams; ++q) {
              const Stream& st = streams[q];
              const std::size_t b1 = st.bytes * (fetched + 1) / kChunks;
              for (std::size_t x = (st.bytes * fetched / kChunks) & ~std::size_t{63}; x < b1; x += 64) {
                if (st.write) {
                  __asm__ volatile("prefetchw %0" : : "m"(st.base[x]));  // a no-op where unsupported
                } else {
                  __builtin_prefetch(st.base + x, 0, 3);
                }
              }
            }
            ++fetched;
          }
        }
        // (a) The boundary rows, once the later threads have arrived, so that what they hand to
        // later threads is handed over early.
        if (b.boundary < b.last)
          for (int u = t + 1; u < team; ++u) waited += wait_until([&] { return arrived(u, e); });
        Report r;
        mine.count = 0;
        passes.boundary(b, r, mine);
        published_[t].epoch.store(e, std::memory_order_release);
        // (b) The rest of the block.
        passes.rest(b, r, mine);
        // (c) Earlier threads' hand-overs, the latest thread first.
        for (int from = t - 1; from >= 0; --from) {
          waited += wait_until([&] { return published_[from].epoch.load(std::memory_order_acquire) >= e; });
          passes.receive(b, handover_[from]);
        }
        const double t_decide = omp_get_wtime();
        if (t == 0) my_pairs += t_decide - t_start;
        // The decision, the same in every thread: all have arrived for this step.
        for (int u = 0; u < team; ++u) waited += wait_until([&] { return arrived(u, e); });
        if (!passes.decide(b, combine(e))) {
          if (t == 0) {
            result.completed = k;
            result.stop = Stop::stopped;
          }
          break;
        }
        // (d) The block's update: its sums are complete (no other thread adds to them now).
        passes.finish(b, r);
        const double t_open = omp_get_wtime();
        if (moves && k + 1 < m) {
          passes.open(b, r);
          // Every reader of this thread's shadow copies is past its boundary rows (this thread
          // waited for their hand-over above).
          publish_shadow(t, team, src);
        }
        const double t_end = omp_get_wtime();
        if (t == 0 && moves) my_open += t_end - t_open;
        record_load(t, b, t_end - t_start - waited);
        post(e + 1, r);
        if ((balance_start + k + 1) % kBalanceInterval == 0 && k + 1 < m) {
#pragma omp barrier
#pragma omp master
          rebalance(src);
#pragma omp barrier
        }
      }
      if (t == 0) {
        result.open_seconds = my_open;
        result.pair_seconds = my_pairs;
      }
    }
    if (result.stop == Stop::done) {
      for (int u = 0; u < sync_size_; ++u)
        if (arrival_[u].epoch.load(std::memory_order_acquire) == e0 + m)  // else not in this team
          result.final.add(arrival_[u].report[(e0 + m) & 1]);
    }
    if (moves) {
      balance_steps_ = static_cast<int>((balance_start + result.completed) % kBalanceInterval);
      if (result.stop == Stop::done && result.completed > 0 && balance_steps_ == 0) rebalance(src);
    }
    return result;
  }

 private:
  static constexpr int kBalanceInterval = 32;

  void record_load(int t, const Block& b, double seconds) {
    if (static_cast<std::size_t>(t) >= load_.size()) return;
    load_[t].busy += seconds;
    load_[t].work += static_cast<double>(work_prefix_[b.last] - work_prefix_[b.first]);
  }

  // Prefix sums of the per-row work estimate, and each thread's share of it.
  std::vector<int64_t> work_prefix_{0};
  std::vector<int32_t> reach_;
  std::vector<double> share_;
  std::map<int, std::vector<double>> kept_shares_;  // by team size, for set_team()
  struct alignas(64) ThreadLoad {
    double busy = 0;  // seconds of work (not waiting) since the last rebalance
    double work = 0;  // work-estimate units done in them
  };
  std::vector<ThreadLoad> load_;
  int balance_steps_ = 0;
  // Copies of the shadowed arrays (same indices) that each thread writes for the rows that
  // boundary rows read, after it last changed them; read instead of the originals.
  std::array<std::vector<double>, kShadowed> shadow_;
  std::vector<HandOver> handover_;
  // Per thread: the step whose hand-over it has published (release/acquire).
  struct alignas(64) Published {
    std::atomic<int64_t> epoch{-1};
  };
  std::unique_ptr<Published[]> published_;
  // Per thread: the step it is ready for, with its report of the step before, in two slots (a
  // thread is never more than one step ahead).
  struct alignas(64) Arrival {
    std::atomic<int64_t> epoch{-1};
    Report report[2];
  };
  std::unique_ptr<Arrival[]> arrival_;
  int sync_size_ = 0;
  int64_t epoch_ = 0;
};

}  // namespace segwave::detail
