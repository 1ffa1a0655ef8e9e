// The haptic benchmark: the master chain of Fig. 1 (Smith predictor (45), damping injection
// (46)-(47) and a passivity layer) closed over a delayed channel (12) and an environment, for every
// passivity layer side by side.
//   build/release/bench/imavm_bench_haptic [--out DIR] [--duration S] [--threads N]
//                                          [--grid standard|tuning|held_out]
//                                          [--gamma-T G,...] [--force-scale F,...] [--lead S,...]
//                                          [--layers NAME;...]
// Grid: environments (stiff wall, soft wall, spring, force streams recorded from u_trap_escape and
// corridor) x operator hands (soft, medium, stiff, pushing and pulling; medium and stiff, holding) x round
// trips 0-1 s x channels (constant delay; delay varying by 20 % with 10 ms jitter and 5 % loss, two seeds;
// both again with a device whose damping is 60 % and mass 120 % of the model's). Writes DIR/runs.csv (one row
// per run) and DIR/summary.csv (per layer and round trip), prints the summary and the default the benchmark
// picks: passive in every run and at or below both TDPA baselines at every round trip (on the runs
// where the baseline is passive), then the lowest mean transparency error.
// --grid tuning and --grid held_out: two more grids with other walls, spring, hands, channel seeds
// and streams recorded from other scenarios (tuning: comprehensive, four_robots; held_out: u_trap,
// mapping). --gamma-T and --force-scale add the default with each value of that parameter of (47),
// --lead with each share of the lead along Eq. (43) (“The master leads the received force”). Last, a table of
// the Smith predictor's F* against the slave's present force on the grid's two streams, each recorded again
// at one-way delays of 0.05-0.5 s.
#include <CLI/CLI.hpp>
#include <algorithm>
#include <atomic>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <string>
#include <thread>
#include <vector>

#include "imavm/control/strategy_registry.hpp"
#include "imavm/haptics/smith_predictor.hpp"
#include "imavm_sim/haptic_loop.hpp"
#include "imavm_sim/master_station.hpp"

using namespace imavm;
using namespace imavm::sim;

namespace {

std::vector<HapticLayer> layers(const std::vector<double>& gammas, const std::vector<double>& scales,
                                const std::vector<double>& leads) {
  // the paper's values: b_base, gamma_T of Eq. (47); the model gains of Eq. (45) = K_h, k_guide
  DampingInjectionParams<double> paper;
  paper.b_base = 1.0;
  paper.gamma_T = 5.0;
  paper.force_scale = 0.0;  // Eq. (47) as printed
  const SmithPredictorParams<double> smith = SmithPredictorParams<double>::paper();
  auto make = [&](const char* name, bool inject, PassivityControl pc, bool with_smith, bool credit = false,
                  double b_max = 20.0) {
    HapticLayer l;
    l.name = name;
    l.damping = paper;
    if (!inject) l.damping.b_base = 0.0;
    l.damping.passivity_control = pc;
    l.damping.credit_device_damping = credit;
    l.damping.b_max = b_max;
    if (with_smith) l.smith = smith;
    l.lead.share = 0.0;  // the published chains: no lead along the slave's filter (“The master leads the
                         // received force”)
    l.smith.k_assist = with_smith ? smith.k_assist : 0.0;
    l.smith.k_escape = with_smith ? smith.k_escape : 0.0;
    return l;
  };
  // the library's defaults (SimParams), whatever they are: the pick below checks them
  HapticLayer def;
  def.name = "default";
  const SimParams d = SimParams::finalized_defaults();  // with the default controller's stages
  def.damping = d.damping;
  def.smith = d.smith;
  def.lead = d.lead;
  std::vector<HapticLayer> v = {
      make("none", false, PassivityControl::off, true),
      make("(46)-(47)", true, PassivityControl::off, true),
      make("(46)-(47)+tank", true, PassivityControl::energy_tank, true),
      make("(46)-(47)+TDPA", true, PassivityControl::tdpa, true),
      // Ryu & Hannaford's alpha is unbounded; 2 M_m / dt = 200 N s/m is where the explicit damper
      // itself turns active. The second variant has the device's limit b_max, as the tank has.
      make("TDPA", false, PassivityControl::tdpa, true, false, 200.0),
      make("TDPA, no Smith", false, PassivityControl::tdpa, false, false, 200.0),
      make("TDPA, alpha<=20", false, PassivityControl::tdpa, true),
      make("tank", false, PassivityControl::energy_tank, true),
      make("tank, no Smith", false, PassivityControl::energy_tank, false),
      make("(46)-(47)+tank+B_m, no Smith", true, PassivityControl::energy_tank, false, true),
      def,
  };
  // the master's chain as the controllers run it (SimParams::finalize applies their stages): the
  // paper's, and the default with each master stage left out (docs/stages.md)
  std::vector<std::string> chains = {"paper"};
  for (const StageInfo& st : kStages)
    if (std::string(st.where) == "master") chains.push_back(std::string("imavm-") + st.name);
  for (const std::string& name : chains) {
    SimParams s;
    s.leader.strategy = *parse_strategy(name);
    s.finalize();
    HapticLayer l;
    l.name = "controller " + name;
    l.damping = s.damping;
    l.smith = s.smith;
    l.lead = s.lead;
    v.push_back(l);
  }
  // the default with one damping parameter swept
  auto sweep = [&](const char* key, const std::vector<double>& values,
                   double DampingInjectionParams<double>::*field) {
    for (double x : values) {
      HapticLayer l = def;
      char name[64];
      std::snprintf(name, sizeof name, "default, %s=%g", key, x);
      l.name = name;
      l.damping.*field = x;
      v.push_back(l);
    }
  };
  sweep("gamma_T", gammas, &DampingInjectionParams<double>::gamma_T);
  sweep("force_scale", scales, &DampingInjectionParams<double>::force_scale);
  for (double x : leads) {  // the predictor's lead along Eq. (43) (“The master leads the received force”)
    HapticLayer l = def;
    char name[64];
    std::snprintf(name, sizeof name, "default, lead=%g", x);
    l.name = name;
    l.lead.share = x;
    v.push_back(l);
  }
  return v;
}

struct Row {
  std::string layer, env, hand, channel;
  double rtt;
  HapticRunResult r;
};

// One grid of the benchmark: the walls (stiffness [N/m], distance ahead of the slave [m]), the
// spring [N/m], the two scenarios whose force streams are replayed, the hands and the first seed of
// the channels. The standard grid chooses the default; the tuning and held-out grids are disjoint
// from it (docs/performance.md).
struct GridSpec {
  double stiff_wall[2], soft_wall[2], spring;
  const char* streams[2];
  std::vector<HandModel> hands;
  std::uint64_t seed0;
};
const GridSpec kStandard{{400.0, 0.1},
                         {40.0, 0.1},
                         4.0,
                         {"u_trap_escape", "corridor"},
                         {{"soft", 60.0, 0.5},
                          {"medium", 150.0, 1.0},
                          {"stiff", 400.0, 2.0},
                          {"holding medium", 150.0, 1.0, true, 1.0},
                          {"holding stiff", 400.0, 2.0, true, 1.0}},
                         0};
const GridSpec kTuning{{250.0, 0.15},
                       {70.0, 0.05},
                       2.5,
                       {"comprehensive", "four_robots"},
                       {{"soft", 90.0, 0.7},
                        {"medium", 220.0, 1.5},
                        {"stiff", 320.0, 1.2},
                        {"holding soft", 90.0, 0.7, true, 0.8},
                        {"holding stiff", 320.0, 1.2, true, 1.3}},
                       10};
const GridSpec kHeldOut{{320.0, 0.12},
                        {55.0, 0.08},
                        3.2,
                        {"u_trap", "mapping"},
                        {{"soft", 75.0, 0.6},
                         {"medium", 180.0, 1.3},
                         {"stiff", 360.0, 1.6},
                         {"holding medium", 180.0, 1.3, true, 0.9},
                         {"holding stiff", 360.0, 1.6, true, 1.2}},
                        20};

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"imavm haptic benchmark: passivity and transparency of the master chain under delay"};
  std::string out = "out/haptic";
  double duration = 20.0;
  unsigned threads = std::max(1u, std::min(2u, std::thread::hardware_concurrency()));
  app.add_option("--out", out, "Output directory (runs.csv, summary.csv)");
  app.add_option("--duration", duration, "Seconds per run")->check(CLI::Range(1.0, 600.0));
  app.add_option("--threads", threads, "Worker threads")->check(CLI::Range(1u, 64u));
  std::string grid = "standard";
  std::vector<double> gammas, scales, leads;
  std::string only;
  app.add_option("--grid", grid,
                 "standard (the grid the default is chosen on), tuning or held_out (two disjoint ones)")
      ->check(CLI::IsMember({"standard", "tuning", "held_out"}));
  app.add_option("--gamma-T", gammas, "also run the default with each gamma of Eq. (47) [1/s]")
      ->delimiter(',')
      ->check(CLI::Range(0.0, 100.0));
  app.add_option("--force-scale", scales, "also run the default with each force_scale of Eq. (47) [N]")
      ->delimiter(',')
      ->check(CLI::Range(0.0, 100.0));
  app.add_option("--lead", leads,
                 "also run the default with each share of the lead along Eq. (43) (“The master leads the "
                 "received force”)")
      ->delimiter(',')
      ->check(CLI::Range(0.0, 1.0));
  app.add_option("--layers", only, "run only these layers (names separated by ';'; default: all)");
  CLI11_PARSE(app, argc, argv);
  const GridSpec& g = grid == "tuning" ? kTuning : grid == "held_out" ? kHeldOut : kStandard;
  std::vector<HapticLayer> lay;
  for (const HapticLayer& l : layers(gammas, scales, leads))
    if (only.empty() || (";" + only + ";").find(";" + l.name + ";") != std::string::npos) lay.push_back(l);
  if (lay.empty()) {
    std::fprintf(stderr, "imavm_bench_haptic: error: --layers '%s' names no layer\n", only.c_str());
    return 2;
  }

  const std::string dir = data_dir();
  std::fprintf(stderr, "recording force streams from the simulator...\n");
  static const ForceStream stream_a =
      record_stream(dir + "/config/scenarios/" + g.streams[0] + ".yaml", duration);
  static const ForceStream stream_b =
      record_stream(dir + "/config/scenarios/" + g.streams[1] + ".yaml", duration);
  const std::vector<HapticEnvironment> envs = {
      {"stiff wall", HapticEnvironment::Kind::wall, g.stiff_wall[0], g.stiff_wall[1], nullptr},
      {"soft wall", HapticEnvironment::Kind::wall, g.soft_wall[0], g.soft_wall[1], nullptr},
      {"spring", HapticEnvironment::Kind::spring, g.spring, 0.0, nullptr},
      {std::string("stream ") + g.streams[0], HapticEnvironment::Kind::stream, 0.0, 0.0, &stream_a},
      {std::string("stream ") + g.streams[1], HapticEnvironment::Kind::stream, 0.0, 0.0, &stream_b}};
  const std::vector<HandModel>& hands = g.hands;
  const std::vector<double> rtts = {0.0, 0.05, 0.1, 0.2, 0.3, 0.5, 0.7, 1.0};
  // channels, and the real device against the master's model of it (Eq. (10)): nominal, or a
  // device with 60 % of the modelled damping and 120 % of the modelled mass
  struct ChannelCase {
    const char* name;
    double variation, jitter, loss;
    std::uint64_t seed;
    double damping_scale, mass_scale;
  };
  const std::uint64_t s0 = g.seed0;
  const std::vector<ChannelCase> channels = {{"constant", 0.0, 0.0, 0.0, s0 + 1, 1.0, 1.0},
                                             {"varying/seed1", 0.2, 0.01, 0.05, s0 + 1, 1.0, 1.0},
                                             {"varying/seed2", 0.2, 0.01, 0.05, s0 + 2, 1.0, 1.0},
                                             {"constant/mismatch", 0.0, 0.0, 0.0, s0 + 1, 0.6, 1.2},
                                             {"varying/mismatch", 0.2, 0.01, 0.05, s0 + 3, 0.6, 1.2}};

  std::vector<HapticRunSpec> specs;
  std::vector<Row> rows;
  for (const auto& l : lay)
    for (const auto& e : envs)
      for (const auto& h : hands)
        for (double rtt : rtts)
          for (const auto& c : channels) {
            HapticRunSpec s;
            s.env = e;
            s.hand = h;
            s.layer = l;
            s.rtt = rtt;
            s.variation = c.variation;
            s.jitter = c.jitter;
            s.loss = c.loss;
            s.seed = c.seed;
            s.device_damping_scale = c.damping_scale;
            s.device_mass_scale = c.mass_scale;
            s.duration = duration;
            specs.push_back(s);
            rows.push_back({l.name, e.name, h.name, c.name, rtt, {}});
          }
  std::atomic<std::size_t> next{0};
  std::vector<std::thread> pool;
  for (unsigned w = 0; w < threads; ++w)
    pool.emplace_back([&] {
      for (std::size_t i = next++; i < specs.size(); i = next++) rows[i].r = run_haptic(specs[i]);
    });
  for (auto& t : pool) t.join();

  std::filesystem::create_directories(out);
  {
    std::ofstream f(out + "/runs.csv");
    f << "layer,environment,hand,channel,rtt_s,min_energy_j,passive,rms_error_n,peak_error_n,max_drift_m,"
         "oscillation_mps,changed_fraction,rms_env_force_n\n";
    for (const auto& r : rows)
      f << '"' << r.layer << "\"," << r.env << ',' << r.hand << ',' << r.channel << ',' << r.rtt << ','
        << r.r.min_energy_j << ',' << (r.r.passive() ? 1 : 0) << ',' << r.r.rms_error_n << ','
        << r.r.peak_error_n << ',' << r.r.max_drift_m << ',' << r.r.oscillation_mps << ','
        << r.r.changed_fraction << ',' << r.r.rms_env_force_n << '\n';
  }
  // summary per layer and round trip
  struct Agg {
    int n = 0, passive = 0;
    double min_energy = 0, rms = 0, peak = 0, drift = 0, osc = 0, changed = 0, changed_max = 0;
  };
  std::map<std::pair<std::string, double>, Agg> agg;
  std::map<std::string, Agg> total;
  for (const auto& r : rows) {
    for (Agg* a : {&agg[{r.layer, r.rtt}], &total[r.layer]}) {
      ++a->n;
      a->passive += r.r.passive() ? 1 : 0;
      a->min_energy = std::min(a->min_energy, r.r.min_energy_j);
      a->rms += r.r.rms_error_n;
      a->peak = std::max(a->peak, r.r.peak_error_n);
      a->drift = std::max(a->drift, r.r.max_drift_m);
      a->osc += r.r.oscillation_mps;
      a->changed += r.r.changed_fraction;
      a->changed_max = std::max(a->changed_max, r.r.changed_fraction);
    }
  }
  std::ofstream f(out + "/summary.csv");
  f << "layer,rtt_s,runs,passive_runs,min_energy_j,mean_rms_error_n,max_peak_error_n,max_drift_m,"
       "mean_oscillation_mps,mean_changed_fraction,max_changed_fraction\n";
  std::printf("%-16s %6s %8s %10s %9s %9s %8s %9s %8s %8s\n", "layer", "RTT", "passive", "minE [J]",
              "RMS e [N]", "peak [N]", "drift[m]", "osc[mm/s]", "changed", "chg max");
  for (const auto& l : lay)
    for (double rtt : rtts) {
      const Agg& a = agg[{l.name, rtt}];
      f << '"' << l.name << "\"," << rtt << ',' << a.n << ',' << a.passive << ',' << a.min_energy << ','
        << a.rms / a.n << ',' << a.peak << ',' << a.drift << ',' << a.osc / a.n << ',' << a.changed / a.n
        << ',' << a.changed_max << '\n';
      std::printf("%-16s %6.2f %4d/%-3d %10.3g %9.3f %9.3f %8.3f %9.2f %7.1f%% %7.1f%%\n", l.name.c_str(),
                  rtt, a.passive, a.n, a.min_energy, a.rms / a.n, a.peak, a.drift, 1e3 * a.osc / a.n,
                  100 * a.changed / a.n, 100 * a.changed_max);
    }
  // every layer against each TDPA baseline on the runs where that baseline is passive (the same
  // environment, hand and channel): transparency where both keep the operator port passive. A
  // layer meets the target when it is at or below both baselines at every round trip.
  const std::size_t per_layer = rows.size() / lay.size();
  std::vector<bool> meets(lay.size(), true);
  int baselines = 0;
  for (const char* base : {"TDPA", "TDPA, no Smith"}) {
    std::size_t b0 = lay.size();
    for (std::size_t k = 0; k < lay.size(); ++k)
      if (lay[k].name == base) b0 = k;
    if (b0 == lay.size()) continue;
    ++baselines;
    for (std::size_t d = 0; d < lay.size(); ++d) {
      const bool shown = lay[d].name.rfind("default", 0) == 0;
      if (shown)
        std::printf("\n%s against %s, on the runs where %s is passive:\n%6s %6s %12s %12s\n",
                    lay[d].name.c_str(), base, base, "RTT", "runs", "default [N]", "baseline [N]");
      for (double rtt : rtts) {
        int n = 0;
        double e_def = 0, e_base = 0;
        for (std::size_t j = 0; j < per_layer; ++j) {
          const Row& br = rows[b0 * per_layer + j];
          const Row& dr = rows[d * per_layer + j];
          if (br.rtt != rtt || !br.r.passive()) continue;
          ++n;
          e_def += dr.r.rms_error_n;
          e_base += br.r.rms_error_n;
        }
        if (n && e_def > e_base) meets[d] = false;
        if (n && shown) std::printf("%6.2f %6d %12.4f %12.4f\n", rtt, n, e_def / n, e_base / n);
      }
    }
  }

  std::printf("\n%-16s %8s %10s %9s %8s %s\n", "layer (all)", "passive", "minE [J]", "RMS e [N]", "changed",
              baselines == 2 ? " <= TDPA at every RTT" : "");
  std::string pick;
  double best = 1e300;
  for (std::size_t k = 0; k < lay.size(); ++k) {
    const Agg& a = total[lay[k].name];
    std::printf("%-16s %4d/%-4d %10.3g %9.4f %7.1f%% %s\n", lay[k].name.c_str(), a.passive, a.n, a.min_energy,
                a.rms / a.n, 100 * a.changed / a.n, baselines == 2 ? (meets[k] ? " yes" : " no") : "");
    if (a.passive == a.n && (baselines < 2 || meets[k]) && a.rms / a.n < best) {
      best = a.rms / a.n;
      pick = lay[k].name;
    }
  }
  if (baselines == 2)
    std::printf(
        "\nDefault by the benchmark (passive in every run, at or below both TDPA baselines at every round "
        "trip, then the lowest mean RMS error): %s\n",
        pick.empty() ? "none" : pick.c_str());
  else
    std::printf(
        "\nDefault by the benchmark (passive in every run, lowest mean RMS error; run both TDPA baselines "
        "to check the round trips too): %s\n",
        pick.empty() ? "none passive" : pick.c_str());

  // the Smith predictor's F* on streams recorded from the two scenarios at one-way delays of
  // 0.05-0.5 s, replayed with their own f_h, F_recv, target and RTT: distance to the force the
  // slave computed at the same instant, against the received force
  std::printf("\nSmith predictor (45) on recorded streams (RMS distance to the slave's present force):\n");
  std::printf("%-16s %8s %12s %14s %16s %12s\n", "stream", "T_b [s]", "F_recv [N]", "F*, K=K_h [N]",
              "F*, default [N]", "default/F_recv");
  SimParams sp;
  sp.finalize();
  const MasterStationParams<double> ms = master_station_params(sp);
  for (const char* name : g.streams)
    for (double Tb : {0.05, 0.15, 0.25, 0.5}) {
      const std::string d = format_number(Tb);
      const ForceStream st = record_stream(dir + "/config/scenarios/" + name + ".yaml", duration,
                                           {"channel.forward_delay=" + d, "channel.backward_delay=" + d});
      const SmithReplay r = replay_smith(st, ms.lead, ms.smith);
      std::printf("%-16s %8.2f %12.4f %14.4f %16.4f %12.3f\n", name, Tb, r.recv, r.paper, r.predictor,
                  r.predictor / std::max(r.recv, 1e-300));
    }
  std::printf("Files: %s/runs.csv, %s/summary.csv\n", out.c_str(), out.c_str());
  return 0;
}
