#pragma once
// Conversions between (stiffness, dashpot) and (contact duration, restitution) for a linear
// spring-dashpot pair of reduced mass m_eff. gamma is in kg/s (F = -gamma v).
#include <cmath>
#include <numbers>

namespace rheodem {

struct SpringDashpot { double k = 0, gamma = 0; };

inline double contact_duration(double k, double gamma, double m_eff) {
  const double eta = gamma / (2.0 * m_eff);
  const double w2 = k / m_eff - eta * eta;
  return w2 > 0 ? std::numbers::pi / std::sqrt(w2) : INFINITY;  // overdamped: no rebound
}

inline double restitution(double k, double gamma, double m_eff) {
  const double tc = contact_duration(k, gamma, m_eff);
  return std::isfinite(tc) ? std::exp(-gamma / (2.0 * m_eff) * tc) : 0.0;
}

inline SpringDashpot from_duration_restitution(double t_c, double e, double m_eff) {
  const double eta = -std::log(e) / t_c;
  const double w = std::numbers::pi / t_c;
  return {m_eff * (w * w + eta * eta), 2.0 * m_eff * eta};
}

// The dashpot that gives restitution e for stiffness k.
inline double dashpot_for_restitution(double k, double e, double m_eff) {
  const double le = std::log(e);
  return 2.0 * std::sqrt(k * m_eff) * (-le) / std::sqrt(std::numbers::pi * std::numbers::pi + le * le);
}

}  // namespace rheodem
