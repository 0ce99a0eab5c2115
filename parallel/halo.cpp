#include "parallel/halo.hpp"

namespace rheodem {

std::vector<std::uint32_t> Halo::prune(Particles& p, const Domain& dom, const std::vector<std::uint8_t>& keep) {
  const int me = dom.rank(), n_ranks = dom.size();
  // Each source rank learns which of the images it sends are kept (one flag per image, in its
  // send order).
  std::vector<std::vector<double>> out(n_ranks);
  Received in;
  if (dom.parallel()) {
    for (int r = 0; r < n_ranks; ++r)
      if (r != me)
        for (int k = 0; k < recv_count_[r]; ++k) out[r].push_back(keep[recv_first_[r] + k]);
    in = exchange(dom, out);
  }
  n_remote_sent_ = 0;
  for (int r = 0; r < n_ranks; ++r) {
    std::vector<Entry>& list = send_[r];
    std::size_t kept = 0;
    for (std::size_t k = 0; k < list.size(); ++k) {
      const bool wanted = r == me ? keep[recv_first_[me] + k] != 0 : in.data[in.offset[r] + k] != 0;
      if (wanted) list[kept++] = list[k];
    }
    list.resize(kept);
    if (r != me) n_remote_sent_ += kept;
  }
  n_ghosts_ = 0;
  for (int r = 0; r < n_ranks; ++r) {
    int kept = 0;
    for (int k = 0; k < recv_count_[r]; ++k) kept += keep[recv_first_[r] + k] != 0;
    recv_first_[r] = static_cast<int>(n_ghosts_);
    recv_count_[r] = kept;
    n_ghosts_ += kept;
  }
  plan_messages(dom);
  return p.keep_ghosts(keep);
}

// A refresh sends kState doubles per image to its rank and receives kState per ghost from it,
// and one more each way where every rank reaches every other (update's carried value); a force
// return the other way round, kForce each. Collective: whether every rank reaches every other is
// agreed by all.
void Halo::plan_messages(const Domain& dom) {
  const int me = dom.rank(), n_ranks = dom.size();
  int every = 1;
  for (int r = 0; r < n_ranks; ++r)
    if (r != me && (send_[r].empty() || recv_count_[r] == 0)) every = 0;
  carries_every_rank_ = dom.min(every) == 1;
  // The refresh's messages end with the carried value (update's carried_max).
  const int carried = carries_every_rank_ ? 1 : 0;
  auto plan = [&](Wire& wire, int doubles, int tag, bool images_out) {
    const int extra = images_out ? carried : 0;
    wire.out_first.assign(n_ranks, 0);
    wire.in_first.assign(n_ranks, 0);
    wire.sends.clear();
    wire.recvs.clear();
    std::size_t n_out = 0, n_in = 0;
    for (int r = 0; r < n_ranks; ++r) {
      if (r == me) continue;
      const std::size_t images = send_[r].size(), ghosts = static_cast<std::size_t>(recv_count_[r]);
      wire.out_first[r] = n_out;
      wire.in_first[r] = n_in;
      n_out += doubles * (images_out ? images : ghosts) + extra;
      n_in += doubles * (images_out ? ghosts : images) + extra;
    }
    wire.out.resize(n_out);
    wire.in.resize(n_in);
    for (int r = 0; r < n_ranks; ++r) {
      if (r == me) continue;
      const std::size_t images = send_[r].size(), ghosts = static_cast<std::size_t>(recv_count_[r]);
      const int out_count = static_cast<int>(doubles * (images_out ? images : ghosts)) + extra;
      const int in_count = static_cast<int>(doubles * (images_out ? ghosts : images)) + extra;
      wire.sends.push_back({r, wire.out.data() + wire.out_first[r], out_count, tag});
      wire.recvs.push_back({r, wire.in.data() + wire.in_first[r], in_count, tag});
    }
  };
  plan(state_, kState, kTagState, true);
  plan(force_, kForce, kTagForce, false);
  // Collective (build and prune run on every rank): a mailbox per wire, made again when some
  // rank's messages outgrow it, with room for growth so that this is rare.
  if (!dom.parallel() || !dom.shared_memory_halo() || !shared_node_) return;
  // One reduction for both wires: how many ranks outgrew each mailbox.
  Wire* const wires[2] = {&state_, &force_};
  double outgrown[2];
  for (int k = 0; k < 2; ++k)
    outgrown[k] = !wires[k]->mailbox || wires[k]->out.size() > wires[k]->mailbox->capacity() ? 1.0 : 0.0;
  dom.sum_in_place(outgrown, 2);
  for (int k = 0; k < 2; ++k) {
    if (outgrown[k] == 0) continue;
    Wire& wire = *wires[k];
    wire.mailbox.reset();
    wire.mailbox = SharedMailbox::create(dom, 2 * wire.out.size() + 1024);
    if (!wire.mailbox) {  // not one node: plain messages from now on
      shared_node_ = false;
      return;
    }
  }
}

void Halo::reverse_add(std::vector<double>& values, const Domain& dom) const {
  const int me = dom.rank(), n_ranks = dom.size();
  const std::size_t n0 = values.size() - n_ghosts_;
  std::vector<std::vector<double>> out(n_ranks);
  Received in;
  if (dom.parallel()) {
    for (int r = 0; r < n_ranks; ++r)
      if (r != me)
        out[r].assign(values.begin() + n0 + recv_first_[r], values.begin() + n0 + recv_first_[r] + recv_count_[r]);
    in = exchange(dom, out);
  }
  for (int r = 0; r < n_ranks; ++r)
    for (std::size_t k = 0; k < send_[r].size(); ++k)
      values[send_[r][k].local] += r == me ? values[n0 + recv_first_[me] + k] : in.data[in.offset[r] + k];
}

void Halo::forward_copy(std::vector<double>& values, const Domain& dom) const {
  const int me = dom.rank(), n_ranks = dom.size();
  const std::size_t n0 = values.size() - n_ghosts_;
  for (std::size_t k = 0; k < send_[me].size(); ++k) values[n0 + recv_first_[me] + k] = values[send_[me][k].local];
  if (!dom.parallel()) return;
  std::vector<std::vector<double>> out(n_ranks);
  for (int r = 0; r < n_ranks; ++r)
    if (r != me)
      for (const Entry& e : send_[r]) out[r].push_back(values[e.local]);
  const Received in = exchange(dom, out);
  for (int r = 0; r < n_ranks; ++r)
    if (r != me)
      for (int k = 0; k < recv_count_[r]; ++k) values[n0 + recv_first_[r] + k] = in.data[in.offset[r] + k];
}

}  // namespace rheodem
