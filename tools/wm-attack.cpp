// wm-attack: the attacks of docs/attacks.md. Thin: parse the attack (or a chain of them), call
// libwm (wm/attack.hpp), write the document back in the input's format unless -o or --format
// says otherwise: with only the positions changed, or, after an attack that changes the
// topology, rebuilt by wm::rewrite_document (wm/rewrite.hpp). The loop over inputs is the CLI
// layer's (docs/cli.md).
#include <array>
#include <cstdio>
#include <cstdlib>
#include <mutex>
#include <sstream>
#include <variant>

#include "cli.hpp"
#include "wm/attack.hpp"
#include "wm/topology.hpp"
#include "wm/error.hpp"

namespace {

const wmcli::ToolInfo kInfo{
    "wm-attack",
    "attack meshes: noise, smoothing, quantization, similarity, cropping, re-meshing",
    "Attack a mesh by moving its vertices (every other datum of the file is kept) or by changing its topology (the "
    "file is rebuilt consistently, every attribute interpolated or copied). The output has the input's format (a glTF "
    "on stdout is a GLB), unless -o's extension or --format says otherwise. Random attacks are seeded and give the "
    "same bytes on every machine and for any thread count. crop, reorder, subdivide, simplify and draco change the "
    "topology. chain runs several attacks in one process; a step without --seed uses the chain's seed plus its "
    "index, from 0.",
    {{"wm-attack noise --amplitude 0.05 --seed 1 marked.obj -o attacked.obj",
      "Noise of 5 % of the mean edge length on every coordinate."},
     {"wm-attack taubin --iterations 5 < m.glb | wm-attack rotate --x 22 --y 11 > attacked.glb",
      "Attacks through a pipe, GLB in and out."},
     {"wm-attack chain \"taubin --iterations 5\" \"noise --amplitude 0.1\" in.ply -o out.ply",
      "Two attacks in one process."},
     {"wm-attack --out-dir attacked/ simplify --ratio 0.5 marked/*.glb", "Half of the edges of every file."}},
    false,
    true,
    "attacked",
    ""};

const char* const kAttacks[] = {"noise",      "taubin", "laplacian", "quantize",  "rotate",   "scale", "translate",
                                "similarity", "crop",   "reorder",   "subdivide", "simplify", "draco"};

// One step: an attack that moves positions, or one that changes the topology.
using Step = std::variant<wm::Attack, wm::TopologyAttack>;

bool is_attack_name(const std::string& word) {
  for (const char* a : kAttacks)
    if (word == a) return true;
  return false;
}

// Every parameter of every attack; one instance per parse (the main command line or a chain step).
struct Params {
  wm::NoiseOptions noise;
  std::string relative_to = "edge", distribution = "uniform";
  wm::TaubinOptions taubin;
  wm::LaplacianOptions laplacian;
  wm::QuantizeOptions quantize;
  wm::RotateOptions rotate;
  std::string rotate_about = "origin";
  wm::ScaleOptions scale;
  std::string scale_about = "origin";
  std::string by;  // "X,Y,Z"
  wm::SimilarityOptions similarity;
  wm::CropOptions crop;
  std::string crop_axis = "x";
  wm::SubdivideOptions subdivide;
  wm::SimplifyOptions simplify;
  wm::DracoOptions draco;
  std::string scheme = "midpoint";
  std::uint64_t seed = 0;
  CLI::Option* seed_option = nullptr;
  std::vector<std::pair<std::string, CLI::App*>> commands;
};

// Defines the attack subcommands on `app` (the tool itself, or the parser of one chain step).
void define_attacks(CLI::App& app, Params& p) {
  p.seed_option =
      app.add_option("--seed", p.seed, "Seed of the random attacks (noise, similarity, reorder); default 0");
  auto sub = [&](const char* name, const char* help) {
    CLI::App* s = app.add_subcommand(name, help);
    s->fallthrough();  // -o, --seed, INPUT… belong to the tool
    p.commands.emplace_back(name, s);
    return s;
  };
  CLI::App* s = sub("noise", "Per-coordinate noise of amplitude A·l (paper §6.3.1)");
  s->add_option("--amplitude", p.noise.amplitude,
                "A, a fraction of l (0.1 = 10 %); the benchmark's 0.05 % relative to the centroid is 0.0005")
      ->required();
  s->add_option("--relative-to", p.relative_to,
                "l: edge = mean edge length (paper), centroid = mean vertex distance to the centroid (benchmark)")
      ->check(CLI::IsMember({"edge", "centroid"}));
  s->add_option("--distribution", p.distribution, "uniform in [-A·l, A·l], or gaussian with σ = A·l")
      ->check(CLI::IsMember({"uniform", "gaussian"}));

  s = sub("taubin", "Taubin λ|μ smoothing, uniform weights (paper §6.3.2)");
  s->add_option("--lambda", p.taubin.lambda, "λ > 0 (default 0.6307)");
  s->add_option("--mu", p.taubin.mu, "μ < -λ (default -0.6352)");
  s->add_option("--iterations", p.taubin.iterations, "λ then μ steps (default 10)");

  s = sub("laplacian", "Laplacian smoothing x += λ·(mean of neighbours − x) (benchmark)");
  s->add_option("--lambda", p.laplacian.lambda, "λ (default 0.03)");
  s->add_option("--iterations", p.laplacian.iterations, "steps (default 10; benchmark 5, 10, 30, 50)");

  s = sub("quantize", "Snap each coordinate to 2^R values spanning the bounding box (benchmark)");
  s->add_option("--bits", p.quantize.bits, "R in [1, 32] (default 10; benchmark 11…7)");

  s = sub("rotate", "Rotate about x, then y, then z (fixed axes: R = Rz·Ry·Rx)");
  s->add_option("--x", p.rotate.x_degrees, "degrees about x");
  s->add_option("--y", p.rotate.y_degrees, "degrees about y");
  s->add_option("--z", p.rotate.z_degrees, "degrees about z");
  s->add_option("--about", p.rotate_about, "origin (default) or centroid")
      ->check(CLI::IsMember({"origin", "centroid"}));

  s = sub("scale", "Uniform scale");
  s->add_option("--factor", p.scale.factor, "S ≠ 0")->required();
  s->add_option("--about", p.scale_about, "origin (default) or centroid")->check(CLI::IsMember({"origin", "centroid"}));

  s = sub("translate", "Translate by a vector");
  s->add_option("--by", p.by, "X,Y,Z, e.g. --by 0.1,0,-2")->required();

  s = sub("similarity", "Random similarity x ← s·Q·x + t, seeded (benchmark-style)");
  s->add_option("--min-scale", p.similarity.min_scale, "smallest s (default 0.5)");
  s->add_option("--max-scale", p.similarity.max_scale, "largest s (default 2)");
  s->add_option("--translation", p.similarity.translation,
                "each component of t in [-T, T]·bounding-box diagonal (default T = 1)");

  s = sub("crop", "Cut by a plane orthogonal to an axis, removing a fraction F of the vertices (topology)");
  s->add_option("--fraction", p.crop.fraction, "F in [0, 1): the vertices with the largest coordinates go")->required();
  s->add_option("--axis", p.crop_axis, "x (default), y or z")->check(CLI::IsMember({"x", "y", "z"}));

  sub("reorder", "Random vertex and face order, corners rotated, seeded (topology)");

  s = sub("subdivide", "1-to-4 subdivision, every attribute interpolated (topology)");
  s->add_option("--scheme", p.scheme, "midpoint (default; semi-regular over the input), loop or sqrt3 (OpenMesh)")
      ->check(CLI::IsMember({"midpoint", "loop", "sqrt3"}));
  s->add_option("--levels", p.subdivide.levels, "N in [0, 8] (default 1)");

  s = sub("simplify", "Quadric edge collapse (OpenMesh Decimater) to a ratio of the edges (topology)");
  s->add_option("--ratio", p.simplify.ratio, "R in (0, 1]: the fraction of the edges that remains")->required();

  s = sub("draco", "Draco encode and decode, positions quantized to B bits (topology: Draco reorders)");
  s->add_option("--position-bits", p.draco.position_bits, "B in [1, 30] (default 11)");
}

// "X,Y,Z": three numbers, nothing else.
std::array<double, 3> parse_vector(const std::string& text) {
  std::array<double, 3> v{};
  const char* s = text.c_str();
  for (int k = 0; k < 3; ++k) {
    char* end = nullptr;
    v[k] = std::strtod(s, &end);
    if (end == s || (k < 2 && *end != ',') || (k == 2 && *end != 0))
      throw wm::UsageError("translate: --by needs three numbers X,Y,Z, not \"" + text + "\"");
    s = end + 1;
  }
  return v;
}

Step make_attack(const std::string& name, const Params& p, std::uint64_t seed) {
  if (name == "crop") {
    wm::CropOptions o = p.crop;
    o.axis = p.crop_axis == "x" ? 0 : p.crop_axis == "y" ? 1 : 2;
    return wm::TopologyAttack{o};
  }
  if (name == "reorder") return wm::TopologyAttack{wm::ReorderOptions{seed}};
  if (name == "subdivide") {
    wm::SubdivideOptions o = p.subdivide;
    o.scheme = p.scheme == "loop"    ? wm::SubdivisionScheme::loop
               : p.scheme == "sqrt3" ? wm::SubdivisionScheme::sqrt3
                                     : wm::SubdivisionScheme::midpoint;
    return wm::TopologyAttack{o};
  }
  if (name == "simplify") return wm::TopologyAttack{p.simplify};
  if (name == "draco") return wm::TopologyAttack{p.draco};
  if (name == "noise") {
    wm::NoiseOptions o = p.noise;
    o.relative_to = p.relative_to == "edge" ? wm::NoiseScale::edge : wm::NoiseScale::centroid;
    o.distribution = p.distribution == "uniform" ? wm::NoiseDistribution::uniform : wm::NoiseDistribution::gaussian;
    o.seed = seed;
    return wm::Attack{o};
  }
  if (name == "taubin") return wm::Attack{p.taubin};
  if (name == "laplacian") return wm::Attack{p.laplacian};
  if (name == "quantize") return wm::Attack{p.quantize};
  if (name == "rotate") {
    wm::RotateOptions o = p.rotate;
    o.about = p.rotate_about == "origin" ? wm::Pivot::origin : wm::Pivot::centroid;
    return wm::Attack{o};
  }
  if (name == "scale") {
    wm::ScaleOptions o = p.scale;
    o.about = p.scale_about == "origin" ? wm::Pivot::origin : wm::Pivot::centroid;
    return wm::Attack{o};
  }
  if (name == "translate") return wm::Attack{wm::TranslateOptions{parse_vector(p.by)}};
  wm::SimilarityOptions o = p.similarity;
  o.seed = seed;
  return wm::Attack{o};
}

std::string used_command(const Params& p) {
  for (const auto& c : p.commands)
    if (c.second->parsed()) return c.first;
  return "";
}

// One chain step, e.g. "noise --amplitude 0.1 --seed 3". Without its own --seed, step k uses
// the chain's seed + k, so two noise steps of one chain do not repeat the same numbers.
Step parse_step(const std::string& text, std::size_t k, std::uint64_t chain_seed) {
  CLI::App step{"chain step", "step"};
  Params p;
  define_attacks(step, p);
  step.require_subcommand(1, 1);
  try {
    step.parse(text, false);
  } catch (const CLI::ParseError& e) {
    throw wm::UsageError("chain step " + std::to_string(k + 1) + " \"" + text + "\": " + e.what());
  }
  std::uint64_t seed = p.seed_option->count() > 0 ? p.seed : chain_seed + k;
  return make_attack(used_command(p), p, seed);
}

std::string first_word(const std::string& s) {
  std::istringstream in(s);
  std::string w;
  in >> w;
  return w;
}

std::string report_json(const std::string& file, const std::string& output, wm::Format format,
                        const std::vector<wm::AttackReport>& reports) {
  using wmcli::json_number;
  using wmcli::json_string;
  std::ostringstream o;
  o << wmcli::json_head(file) << ",\"output\":" << json_string(output == "-" ? "<stdout>" : output) << ",\"format\":\""
    << wm::format_name(format) << "\",\"attacks\":[";
  for (std::size_t i = 0; i < reports.size(); ++i) {
    const wm::AttackReport& r = reports[i];
    o << (i ? "," : "") << "{\"attack\":" << json_string(r.name);
    for (const auto& n : r.numbers) o << "," << json_string(n.first) << ":" << json_number(n.second);
    for (const auto& n : r.integers) o << "," << json_string(n.first) << ":" << n.second;
    for (const auto& w : r.words) o << "," << json_string(w.first) << ":" << json_string(w.second);
    o << "}";
  }
  o << "]}";
  return o.str();
}

// The steps of the command line: the attack, or the quoted steps of chain; the words of chain
// after its steps are inputs (appended to `inputs`).
std::vector<Step> build_steps(CLI::App* chain, const std::vector<std::string>& chain_items, const Params& p,
                              std::vector<std::string>& inputs) {
  std::vector<Step> steps;
  if (chain->parsed()) {
    std::size_t i = 0;
    for (; i < chain_items.size() && is_attack_name(first_word(chain_items[i])); ++i)
      steps.push_back(parse_step(chain_items[i], i, p.seed));
    for (std::size_t j = i; j < chain_items.size(); ++j) {
      if (is_attack_name(first_word(chain_items[j])) && chain_items[j].find(' ') != std::string::npos)
        throw wm::UsageError("chain: the attack steps must come before the inputs (\"" + chain_items[j] + "\")");
      inputs.push_back(chain_items[j]);
    }
    if (steps.empty()) throw wm::UsageError("chain: give at least one quoted attack, e.g. \"taubin --iterations 5\"");
  } else {
    steps.push_back(make_attack(used_command(p), p, p.seed));
  }
  for (const Step& a : steps) std::visit([](const auto& x) { wm::validate_attack(x); }, a);
  return steps;
}

// Applies the steps to one document: a position attack moves `mesh`; a topology attack rebuilds
// the document in its own format and reads it back, so that the next steps (and the final
// write) work on the new topology.
std::vector<wm::AttackReport> apply_steps(const std::vector<Step>& steps, wm::Document& doc, wm::Mesh& mesh,
                                          const std::string& name, const wm::ReadOptions& ro) {
  std::vector<wm::AttackReport> reports;
  for (const Step& a : steps) {
    if (const auto* t = std::get_if<wm::TopologyAttack>(&a)) {
      wm::AttackReport rep;
      wm::Rewrite rw = wm::topology_rewrite(doc, mesh.positions, *t, &rep);
      wm::WriteOptions same;
      same.output_stem = "step";
      wm::Output o = wm::rewrite_document(doc, rw, same);
      for (const auto& w : o.warnings) wmcli::warn(w);
      doc = wm::read_document(std::move(o.bytes), name, ro, std::move(o.sidecars));
      mesh = doc.mesh;
      reports.push_back(rep);
    } else {
      reports.push_back(wm::apply_attack(mesh, std::get<wm::Attack>(a), name));
    }
    wmcli::info(name + ": " + reports.back().name + " done");
  }
  return reports;
}

wmcli::Result attack_one(const wmcli::Session& session, const wmcli::Input& in, const std::vector<Step>& steps,
                         bool json) {
  // 1. Read the mesh document.
  wm::Document doc = wmcli::read_mesh_document(
      in.path, "wm-attack reads OBJ, PLY, OFF, STL or glTF (write the mesh with wm-synthesize first)");
  for (const auto& w : doc.warnings) wmcli::warn(in.name + ": " + w);
  const wm::ReadOptions ro = wmcli::read_options(in.path);
  // 2. Attack.
  wm::Mesh mesh = doc.mesh;
  std::vector<wm::AttackReport> reports = apply_steps(steps, doc, mesh, in.name, ro);
  // 3. Write in the input's format unless told otherwise.
  const wmcli::Destination dest = session.destination(in, doc.format, doc.format);
  if (!wm::is_mesh_format(dest.format))
    throw wm::UsageError(std::string("wm-attack writes mesh files, not ") + wm::format_name(dest.format));
  wm::Output o = wm::write_document(doc, mesh.positions, wmcli::write_options(dest.path, dest.format));
  for (const auto& w : o.warnings) wmcli::warn(in.name + ": " + w);
  wmcli::write_output(dest.path, o);
  wmcli::Result r;
  if (json) r.json = report_json(in.name, dest.path, dest.format, reports);
  return r;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{kInfo.description, kInfo.name};
  wmcli::Common common;
  Params p;
  wmcli::add_common(app, common, kInfo);
  define_attacks(app, p);
  std::vector<std::string> chain_items;
  CLI::App* chain = app.add_subcommand("chain", "Apply several attacks in order: chain \"ATTACK ARGS\" … [INPUT…]");
  chain->fallthrough();
  chain->add_option("steps", chain_items, "Quoted attack steps, then the inputs");
  app.require_subcommand(1, 1);

  return wmcli::run(kInfo, app, argc, argv, common, [&]() {
    // Every option is validated before any input is read.
    wmcli::Common c = common;
    const std::vector<Step> steps = build_steps(chain, chain_items, p, c.inputs);
    wmcli::Session session(kInfo, c, wmcli::Natural::same);
    return session.each([&](const wmcli::Input& in) { return attack_one(session, in, steps, c.json); });
  });
}
