// Options shared by wm-embed and wm-detect: the watermarking map (paper §4.3.1; docs/keymap.md).
#pragma once

#include <CLI/CLI.hpp>

#include <string>

#include "wm/error.hpp"
#include "wm/keymap.hpp"

namespace wmcli {

struct MapArgs {
  std::string size = "360x180";
  double pole_band = 20.0;
};

inline void add_map_options(CLI::App& app, MapArgs& m) {
  app.add_option("--map", m.size, "Watermarking map size NθxNφ (paper §4.3.1)")->capture_default_str();
  app.add_option("--pole-band", m.pole_band, "Only coefficients with BAND ≤ φ ≤ 180−BAND degrees are used")
      ->check(CLI::Range(0.0, 89.0));
}

inline wm::MapOptions map_options(const MapArgs& m) {
  wm::MapOptions o;
  auto x = m.size.find('x');
  try {
    if (x == std::string::npos) throw std::invalid_argument("");
    std::size_t a = 0, b = 0;
    unsigned long nt = std::stoul(m.size.substr(0, x), &a), np = std::stoul(m.size.substr(x + 1), &b);
    if (a != x || b != m.size.size() - x - 1 || nt == 0 || np == 0 || nt > 1u << 20 || np > 1u << 20)
      throw std::invalid_argument("");
    o.n_theta = std::uint32_t(nt);
    o.n_phi = std::uint32_t(np);
  } catch (const std::logic_error&) {
    throw wm::UsageError("--map " + m.size + ": expected NθxNφ, for example 360x180");
  }
  o.pole_band_deg = m.pole_band;
  wm::validate(o);
  return o;
}

}  // namespace wmcli
