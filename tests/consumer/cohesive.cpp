// A user's own contact law, defined outside gdem: a linear spring-dashpot with a constant
// adhesive pull while the discs overlap. Two discs released apart in contact range stay
// stuck at the overlap where the spring balances the pull, which this program checks.
#include <cmath>
#include <cstdio>

#include "gdem/catalogue.hpp"

namespace user {

/// Normal slot for gdem::contact::Composite: fN = kN h + gN dh/dt - f_adh (may be negative:
/// attraction), gN = 2 zeta sqrt(kN m_ij). Equilibrium overlap h* = f_adh / kN.
class CohesiveNormal {
 public:
  struct Params {
    double kn = 1e4;
    double zeta = 0.7;
    double adhesion = 5.0;  ///< f_adh, force
  };
  CohesiveNormal() = default;
  explicit CohesiveNormal(const Params& p) : p_(p) {}
  double force(const gdem::ContactKinematics& k) const {
    return p_.kn * k.overlap + 2.0 * p_.zeta * std::sqrt(p_.kn * k.reduced_mass) * k.overlap_rate -
           p_.adhesion;
  }
  double stiffness() const { return p_.kn; }
  const Params& params() const { return p_; }

 private:
  Params p_{};
};

using Cohesive = gdem::contact::Composite<CohesiveNormal, gdem::contact::CoulombSpring>;
static_assert(gdem::ContactLaw<Cohesive>);

}  // namespace user

int main() {
  using namespace gdem;
  using Sim = Simulation<user::Cohesive, integrate::Gear3, cell::Fixed, search::VerletList>;
  const Mat2 h = 10.0 * Mat2::Identity();
  Particles<true> p;
  p.add(h.inverse() * Vec2(4.0, 5.0), 0.5, 1.0);
  p.add(h.inverse() * Vec2(4.999, 5.0), 0.5, 1.0);  // overlap 1e-3
  p.v[1] = Vec2(0.05, 0.0);                         // pulled apart, held by adhesion
  Sim sim(user::Cohesive{}, cell::Fixed(h), search::VerletList(0.1), std::move(p), 2e-5);
  sim.run(50000);
  const Vec2 r = h * (sim.particles().s[1] - sim.particles().s[0]);
  const double overlap = 1.0 - r.norm(), expected = 5.0 / 1e4;
  std::printf("overlap %.6g (expected %.6g)\n", overlap, expected);
  return std::abs(overlap - expected) < 1e-2 * expected ? 0 : 1;
}
