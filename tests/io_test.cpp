// Files users open elsewhere: LAMMPS data files (read and written) and VTK snapshots.
#define BOOST_TEST_MODULE io
#include <boost/test/unit_test.hpp>

#include <filesystem>
#include <fstream>
#include <sstream>

#include "gdem/catalogue.hpp"
#include "gdem/io/progress.hpp"
#include "gdem/io/vtk.hpp"
#include "gdem/measure/disc_stress.hpp"
#include "gdem/protocol/lammps_data.hpp"
#include "gdem/protocol/state_file.hpp"
#include "support.hpp"

using namespace gdem;
using protocol::State;

namespace {

State random_state(const Mat2& h, std::size_t n, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  State st;
  st.density = 1.7;
  st.h = h;
  for (std::size_t i = 0; i < n; ++i) {
    st.radius.push_back(0.2 + 0.2 * u(rng));
    st.s.emplace_back(u(rng), u(rng));
    st.v.emplace_back(u(rng) - 0.5, u(rng) - 0.5);
    st.omega.push_back(u(rng) - 0.5);
  }
  return st;
}

State parse(const std::string& text) {
  std::istringstream in(text);
  return protocol::parse_lammps_data(in, "test.data");
}

void expect_error(const std::string& text, const std::string& where, const std::string& what) {
  try {
    parse(text);
    BOOST_ERROR("accepted a bad data file (" << what << ")");
  } catch (const io::InputError& e) {
    BOOST_TEST(e.path() == where, e.what());
    BOOST_TEST(std::string(e.what()).find(what) != std::string::npos, e.what());
  }
}

}  // namespace

BOOST_AUTO_TEST_CASE(lammps_data_round_trip) {
  const State st = random_state(test::sheared(7.0, 0.3), 50, 1);
  const State back = parse(protocol::lammps_data(st));
  BOOST_REQUIRE_EQUAL(back.size(), st.size());
  BOOST_TEST(back.density == st.density, boost::test_tools::tolerance(1e-14));
  BOOST_TEST((back.h - st.h).norm() < 1e-14);
  for (std::size_t i = 0; i < st.size(); ++i) {
    BOOST_TEST(back.radius[i] == st.radius[i]);  // diameters are exact
    const Vec2 ds = back.s[i] - st.s[i];
    BOOST_TEST((ds + image_shift(ds)).norm() < 1e-14);
    BOOST_TEST((back.v[i] - st.v[i]).norm() < 1e-15);
    BOOST_TEST(back.omega[i] == st.omega[i]);
  }
}

BOOST_AUTO_TEST_CASE(lammps_data_of_a_rotated_cell_keeps_the_geometry) {
  // A cell that is not upper triangular goes out rotated: the same lengths, angles, masses.
  Mat2 h;
  h << 6.0, 1.0, 2.0, 5.5;
  const State st = random_state(h, 30, 2);
  const State back = parse(protocol::lammps_data(st));
  BOOST_TEST(back.h(1, 0) == 0.0);
  BOOST_TEST(back.h.determinant() == st.h.determinant(), boost::test_tools::tolerance(1e-13));
  BOOST_TEST(back.h.col(0).norm() == st.h.col(0).norm(), boost::test_tools::tolerance(1e-14));
  BOOST_TEST(back.h.col(1).norm() == st.h.col(1).norm(), boost::test_tools::tolerance(1e-14));
  for (std::size_t i = 1; i < st.size(); ++i) {
    auto dist = [](const State& s, std::size_t a, std::size_t b) {
      const Vec2 ds = s.s[b] - s.s[a];
      return (s.h * (ds + image_shift(ds))).norm();
    };
    BOOST_TEST(dist(back, 0, i) == dist(st, 0, i), boost::test_tools::tolerance(1e-12));
    BOOST_TEST(back.v[i].norm() == st.v[i].norm(), boost::test_tools::tolerance(1e-13));
  }
}

BOOST_AUTO_TEST_CASE(reads_what_lammps_write_data_writes) {
  // Layout of LAMMPS's write_data for atom_style sphere: header comment, tilt line, atoms in
  // any order, image flags, positions possibly outside the box, 3D velocity columns.
  const std::string text =
      "LAMMPS data file via write_data, version 7 Jan 2022, timestep = 1000\n\n"
      "2 atoms\n1 atom types\n\n"
      "-2 2 xlo xhi\n-1.5 2.5 ylo yhi\n-0.5 0.5 zlo zhi\n1 0 0 xy xz yz\n\n"
      "Atoms # sphere\n\n"
      "2 1 1 0.75 3.5 0.5 0 1 0 0\n"
      "1 1 0.5 1.5 -1 -1 0 0 0 0\n\n"
      "Velocities\n\n"
      "1 0.1 0.2 0 0 0 0.3\n"
      "2 -0.1 0 0 0 0 -0.3\n";
  const State st = parse(text);
  BOOST_REQUIRE_EQUAL(st.size(), 2u);
  Mat2 h;
  h << 4.0, 1.0, 0.0, 4.0;
  BOOST_TEST((st.h - h).norm() == 0.0);
  BOOST_TEST(st.radius[0] == 0.25);
  BOOST_TEST(st.radius[1] == 0.5);
  // mass = density 4/3 pi r^3: disc 1 1.5 * 4/3 * pi / 64 = pi/32, areal density 0.5 both.
  BOOST_TEST(st.density == 0.5, boost::test_tools::tolerance(1e-14));
  // Disc 2 at (3.5, 0.5): s = h^-1 (x - lo) is taken from the box origin, then wrapped.
  const Vec2 s2 = h.inverse() * Vec2(3.5 + 2.0, 0.5 + 1.5);  // (1.25, 0.5)
  BOOST_TEST(st.s[1].x() == 0.25, boost::test_tools::tolerance(1e-14));
  BOOST_TEST(st.s[1].y() == s2.y());
  BOOST_TEST(st.v[0].y() == 0.2);
  BOOST_TEST(st.omega[1] == -0.3);
}

BOOST_AUTO_TEST_CASE(bad_lammps_data_is_refused_with_file_and_line) {
  const std::string head = "title\n\n2 atoms\n0 4 xlo xhi\n0 4 ylo yhi\n\nAtoms # sphere\n\n";
  expect_error("title\n\n0 4 xlo xhi\n0 4 ylo yhi\n\nAtoms\n\n1 1 1 1 0 0 0\n", "test.data",
               "atoms");
  expect_error(head + "1 1 1 1 0 0 0\n1 1 1 1 1 1 0\n", "test.data:10", "repeated");
  expect_error(head + "1 1 1 1 0 0 0\n2 1 0.5 1 1 1 0\n", "test.data", "areal density");
  expect_error(head + "1 1 1 1 0 0 0\n2 1 x 1 1 1 0\n", "test.data:10", "expected a number");
  expect_error(head + "1 1 1 1 0 0 0\n", "test.data:7", "lists 1 of 2");
  expect_error("title\n\n1 atoms\n0 4 xlo xhi\n0 4 ylo yhi\n\nAtoms # atomic\n\n1 1 0 0 0\n",
               "test.data:7", "sphere");
  expect_error("title\n\n1 atoms\n1 bonds\n", "test.data:4", "not understood");
  expect_error(
      "title\n\n78020106 atoms\n0 4 xlo xhi\n0 4 ylo yhi\n\nAtoms # sphere\n\n1 1 1 1 0 0 0\n",
      "test.data", "lines follow the header");  // (nothing allocated for 7.8e7)
  // two discs at one place (here across the periodic boundary: x = 0 and x = 4)
  expect_error(head + "1 1 1 1 0 1 0\n2 1 1 1 4 1 0\n", "test.data: Atoms",
               "atom ids 1 and 2 are at the same place");
  // (LAMMPS takes any blanks between a header line's words)
  BOOST_TEST(parse("title\n\n1 atoms\n0 4\txlo \t xhi\n0 4 ylo yhi\n\nAtoms # sphere\n\n"
                   "1 1 1 1 1 1 0\n")
                 .h(0, 0) == 4.0);
}

BOOST_AUTO_TEST_CASE(state_files_are_told_apart_and_read_only_as_files) {
  const auto dir = std::filesystem::temp_directory_path() / "gdem-io-test";
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir / "a-directory.json");
  // a LAMMPS data file whose title line starts as JSON would
  const std::string data =
      "{ a title }\n\n1 atoms\n0 4 xlo xhi\n0 4 ylo yhi\n\nAtoms # sphere\n\n1 1 1 1 1 1 0\n";
  std::ofstream(dir / "braced.data") << data;
  BOOST_TEST(protocol::read_state(dir / "braced.data").size() == 1u);
  std::ofstream(dir / "broken.json") << data;  // (named as JSON: read as JSON only)
  BOOST_CHECK_THROW(protocol::read_state(dir / "broken.json"), io::InputError);
  try {
    protocol::read_state(dir / "a-directory.json");
    BOOST_ERROR("a directory was read as a state file");
  } catch (const io::InputError& e) {
    BOOST_TEST(std::string(e.what()).find("not a regular file") != std::string::npos, e.what());
  }
  BOOST_CHECK_THROW(io::read_json_file((dir / "a-directory.json").string(), "protocol file"),
                    io::InputError);
  std::filesystem::remove_all(dir);
}

BOOST_AUTO_TEST_CASE(vtk_snapshots_hold_every_disc_and_contact) {
  auto p = test::random_discs<true>(40, 0.4, 0.6, 5);
  const double side = test::side_for_void_ratio(p, 0.15);
  contact::LinearFrictional law({{1e4, 0.5}, {1.0, 0.5, 0.0}});
  Simulation<contact::LinearFrictional, integrate::VelocityVerlet, cell::Fixed, search::CellList>
      sim(law, cell::Fixed(test::square(side)), search::CellList{}, p, 1e-4);
  std::size_t contacts = 0;
  sim.for_each_contact([&](auto, auto, const Vec2&, const Vec2&) { ++contacts; });
  BOOST_REQUIRE(contacts > 20u);
  const std::string discs = io::vtk_discs(sim), lines = io::vtk_contacts(sim);
  BOOST_TEST(discs.find("NumberOfPoints=\"40\" NumberOfVerts=\"40\"") != std::string::npos);
  BOOST_TEST(lines.find("NumberOfPoints=\"" + std::to_string(2 * contacts) +
                        "\" NumberOfVerts=\"0\" NumberOfLines=\"" + std::to_string(contacts)) !=
             std::string::npos);
  for (const char* name : {"radius", "velocity", "omega", "force", "stress", "contacts"})
    BOOST_TEST(discs.find("Name=\"" + std::string(name) + "\"") != std::string::npos, name);
  // Per-disc stresses add up to the sample's contact stress.
  const auto sigma = measure::disc_stress(sim);
  Mat2 sum = Mat2::Zero();
  for (std::size_t i = 0; i < sigma.size(); ++i) sum += pi * p.radius[i] * p.radius[i] * sigma[i];
  BOOST_TEST((sum / sim.cell().area() - sim.contact_stress()).norm() <
             1e-12 * sim.contact_stress().norm());
  BOOST_TEST(sim.contact_stress().trace() > 0.0);
}

BOOST_AUTO_TEST_CASE(progress_counts_its_rate_and_eta_from_its_first_update) {
  // A stage resumed at 50 % after 1000 steps: 10 s later, at 2000 steps and 75 %, this run
  // went 100 steps/s and takes 10 s more for the last quarter (counted from the first update,
  // not from step 0: the earlier steps were another run's).
  const std::string line = io::Progress::text("shear", 0.75, 2000, "gamma 0.3", 10.0, 1000, 0.5);
  BOOST_TEST(line == "shear   75.0 %  gamma 0.3  100 steps/s  ETA 10 s");
  // An end not known in advance: the step, no ETA.
  BOOST_TEST(io::Progress::text("compress", -1.0, 600, "p 1", 2.0, 200, -1.0) ==
             "compress  step 600  p 1  200 steps/s");
  // Nothing done yet: no rate, no ETA.
  BOOST_TEST(io::Progress::text("shake", 0.5, 1000, "d", 0.0, 1000, 0.5) ==
             "shake   50.0 %  d  0 steps/s");
}
