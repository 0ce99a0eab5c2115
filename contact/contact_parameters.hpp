#pragma once
// Physical parameters of one particle-particle interaction (one material per scene).
// Each contact part reads only its own block; a part whose block is "off" is not even
// compiled into the force kernel (see contact_law.hpp and select_contact_law).

namespace rheodem {

// How a dashpot coefficient is interpreted.
//  constant:    F = -gamma * v              (gamma in kg/s, MercuryDPM convention)
//  mass_scaled: F = -gamma * m_eff * v      (gamma in 1/s, LAMMPS gran/hooke convention)
enum class DampingMode { constant, mass_scaled };

struct NormalParams {
  double k1 = 0;      // loading stiffness
  double k2max = 0;   // maximal unloading stiffness (== k1: linear spring-dashpot)
  double kc = 0;      // cohesive (adhesive) stiffness, Luding 2008
  double phi_f = 0;   // plastic-depth parameter: k2 reaches k2max at delta_max* = k2max/(k2max-k1) phi_f 2 a12
  double gamma = 0;   // normal dashpot
  bool hysteretic() const { return k2max > k1; }
};

struct TangentialParams {
  double k = 0, gamma = 0;  // spring and dashpot
  double mu_s = 0, mu_d = 0;  // static and dynamic Coulomb coefficients
  bool active() const { return (k > 0 || gamma > 0) && mu_s > 0; }
};

// Rolling and torsion share one form: spring, dashpot, Coulomb limit mu * |f_n|.
struct ResistanceParams {
  double k = 0, gamma = 0;
  double mu = 0;
  bool active() const { return (k > 0 || gamma > 0) && mu > 0; }
};

struct ContactParams {
  NormalParams normal;
  TangentialParams tangential;
  ResistanceParams rolling;
  ResistanceParams torsion;
  DampingMode damping = DampingMode::constant;
};

}  // namespace rheodem
