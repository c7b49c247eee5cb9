#include "identification/internal/modal_spectrum_residual.h"

#include <Eigen/Cholesky>
#include <cassert>
#include <cmath>

#include "internal/hermitian.h"
#include "internal/parallel.h"

namespace suspcal::internal {
namespace {

using Complex = std::complex<double>;
constexpr double kTwoPi = 6.283185307179586;
const Complex kI(0, 1);

}  // namespace

ModalSpectrumModel::ModalSpectrumModel(int channels, double sample_rate_hz,
                                       std::vector<int> references, int background_terms,
                                       double reference_hz, double delay_s,
                                       bool two_tracks)
    : channels_(channels),
      sample_rate_(sample_rate_hz),
      references_(std::move(references)),
      background_terms_(background_terms),
      reference_hz_(reference_hz),
      delay_s_(delay_s),
      two_tracks_(two_tracks) {
  assert(channels > 0 && sample_rate_hz > 0 && background_terms >= 1 && reference_hz > 0 &&
         delay_s >= 0 && (!two_tracks || delay_s > 0));
}

Eigen::VectorXcd ModalSpectrumModel::Shape(const double* theta, int r) const {
  const double* p = theta + ModeOffset(r) + 2;
  Eigen::VectorXcd phi(channels_);
  for (int c = 0, j = 0; c < channels_; ++c) {
    if (c == references_[r]) {
      phi(c) = 1;
    } else {
      phi(c) = Complex(p[2 * j], p[2 * j + 1]);
      ++j;
    }
  }
  return phi;
}

void ModalSpectrumModel::AddModes(const double* theta, const std::vector<Complex>& z,
                                  const std::vector<double>& f,
                                  const std::vector<double>& w, Eigen::MatrixXcd* half,
                                  Eigen::MatrixXcd* derivatives) const {
  const int l = channels_;
  auto d = [&](int a) { return derivatives->middleCols(a * l, l); };
  for (int r = 0; r < modes(); ++r) {
    const double* p = theta + ModeOffset(r);
    const double omega = kTwoPi * p[0], zeta = p[1];
    const double root = std::sqrt(std::max(0.0, 1 - zeta * zeta));
    const Complex direction(-zeta, root);  // λ / ω
    const Complex mu = std::exp(omega * direction / sample_rate_);
    // The weighted sums of 1 / (z - μ), 1 / (z - μ̄) and their squares.
    Complex a(0), b(0), a2(0), b2(0);
    for (size_t j = 0; j < z.size(); ++j) {
      const Complex aj = 1.0 / (z[j] - mu), bj = 1.0 / (z[j] - std::conj(mu));
      a += w[j] * aj;
      b += w[j] * bj;
      a2 += w[j] * aj * aj;
      b2 += w[j] * bj * bj;
    }
    const Eigen::VectorXcd phi = Shape(theta, r);
    Eigen::VectorXcd gamma(l);
    for (int c = 0; c < l; ++c)
      gamma(c) = Complex(p[2 * l + 2 * c], p[2 * l + 2 * c + 1]);
    const Eigen::MatrixXcd outer = phi * gamma.transpose();  // φ γᵀ
    *half += outer * a + outer.conjugate() * b;
    // d μ = μ dλ / fs; dP = φγᵀ a² dμ + conj(φγᵀ) b² conj(dμ).
    const Complex dmu_df = mu * kTwoPi * direction / sample_rate_;
    const Complex dmu_dzeta =
        mu * omega * Complex(-1, -zeta / std::max(root, 1e-12)) / sample_rate_;
    if (derivatives == nullptr) {
      if (delay_s_ > 0)
        AddDelayTerms(theta, r, z, f, w, mu, dmu_df, dmu_dzeta, half, nullptr);
      continue;
    }
    const int o = ModeOffset(r);
    d(o) = outer * (a2 * dmu_df) + outer.conjugate() * (b2 * std::conj(dmu_df));
    d(o + 1) = outer * (a2 * dmu_dzeta) + outer.conjugate() * (b2 * std::conj(dmu_dzeta));
    for (int c = 0, j = 0; c < l; ++c) {
      if (c == references_[r]) continue;
      d(o + 2 + 2 * j).row(c) = gamma.transpose() * a + gamma.adjoint() * b;
      d(o + 3 + 2 * j).row(c) = kI * (gamma.transpose() * a - gamma.adjoint() * b);
      ++j;
    }
    for (int c = 0; c < l; ++c) {
      d(o + 2 * l + 2 * c).col(c) = phi * a + phi.conjugate() * b;
      d(o + 2 * l + 2 * c + 1).col(c) = kI * (phi * a - phi.conjugate() * b);
    }
    if (delay_s_ > 0)
      AddDelayTerms(theta, r, z, f, w, mu, dmu_df, dmu_dzeta, half, derivatives);
  }
}

void ModalSpectrumModel::Evaluate(const double* theta, const std::vector<double>& f,
                                  const std::vector<double>& w, Eigen::MatrixXcd* s,
                                  Eigen::MatrixXcd* derivatives) const {
  assert(f.size() == w.size());
  const int l = channels_;
  std::vector<Complex> z(f.size());
  for (size_t j = 0; j < f.size(); ++j)
    z[j] = std::polar(1.0, kTwoPi * f[j] / sample_rate_);
  if (derivatives != nullptr) derivatives->setZero(l, l * num_parameters());
  // dS/dθ_a: the a-th l x l block.
  auto d = [&](int a) { return derivatives->middleCols(a * l, l); };
  s->resize(l, l);
  if (two_tracks_) {
    s->setZero();
    EvaluateTwoTracks(theta, z, f, w, s, derivatives);  // adds H Hᴴ to s
  } else {
    Eigen::MatrixXcd half = Eigen::MatrixXcd::Zero(l, l);  // Σ_j w_j P(z_j)
    AddModes(theta, z, f, w, &half, derivatives);
    *s = half + half.adjoint();
    for (int a = 0; a < BackgroundOffset() && derivatives != nullptr; ++a) {
      d(a) += d(a).adjoint().eval();
    }
  }
  for (int m = 0, e = BackgroundOffset(); m < background_terms_; ++m) {
    double power = 0;  // Σ_j w_j x_j^m, x = (f / f_ref)²
    for (size_t j = 0; j < f.size(); ++j)
      power += w[j] * std::pow((f[j] / reference_hz_) * (f[j] / reference_hz_), m);
    for (int i = 0; i < l; ++i) {
      for (int j = i; j < l; ++j, ++e) {
        (*s)(i, j) += power * theta[e];
        if (j != i) (*s)(j, i) += power * theta[e];
        if (derivatives == nullptr) continue;
        d(e)(i, j) = power;
        d(e)(j, i) = power;
      }
    }
  }
  if (delay_s_ == 0 || two_tracks_) return;
  for (int m = 0, e = DelayedBackgroundOffset(); m < background_terms_; ++m) {
    Complex power(0);  // Σ_j w_j e^(2πi f_j τ) x_j^m
    for (size_t j = 0; j < f.size(); ++j) {
      power += w[j] * std::pow((f[j] / reference_hz_) * (f[j] / reference_hz_), m) *
               std::polar(1.0, kTwoPi * f[j] * delay_s_);
    }
    for (int i = 0; i < l; ++i) {
      for (int j = 0; j < l; ++j, ++e) {
        (*s)(i, j) += power * theta[e];
        (*s)(j, i) += std::conj(power) * theta[e];
        if (derivatives == nullptr) continue;
        d(e)(i, j) += power;
        d(e)(j, i) += std::conj(power);
      }
    }
  }
}

void ModalSpectrumModel::AddDelayTerms(const double* theta, int r,
                                       const std::vector<Complex>& z,
                                       const std::vector<double>& f,
                                       const std::vector<double>& w, Complex mu,
                                       Complex dmu_df, Complex dmu_dzeta,
                                       Eigen::MatrixXcd* half,
                                       Eigen::MatrixXcd* derivatives) const {
  const int l = channels_;
  // The weighted sums of e^(2πi f τ) over z - μ, z - μ̄, z̄ - μ̄, z̄ - μ, and of their
  // squares (the derivatives by μ or μ̄).
  Complex a(0), b(0), c(0), e(0), a2(0), b2(0), c2(0), e2(0);
  const Complex mu_bar = std::conj(mu);
  for (size_t j = 0; j < z.size(); ++j) {
    const Complex delay = w[j] * std::polar(1.0, kTwoPi * f[j] * delay_s_);
    const Complex zb = std::conj(z[j]);
    const Complex aj = 1.0 / (z[j] - mu), bj = 1.0 / (z[j] - mu_bar),
                  cj = 1.0 / (zb - mu_bar), ej = 1.0 / (zb - mu);
    a += delay * aj;
    b += delay * bj;
    c += delay * cj;
    e += delay * ej;
    a2 += delay * aj * aj;
    b2 += delay * bj * bj;
    c2 += delay * cj * cj;
    e2 += delay * ej * ej;
  }
  const double* p = theta + ModeOffset(r);
  const Eigen::VectorXcd phi = Shape(theta, r);
  Eigen::VectorXcd front(l), back(l);  // c_r and d_r
  for (int k = 0; k < l; ++k) {
    front(k) = Complex(p[4 * l + 2 * k], p[4 * l + 2 * k + 1]);
    back(k) = Complex(p[6 * l + 2 * k], p[6 * l + 2 * k + 1]);
  }
  const Eigen::MatrixXcd causal = phi * front.transpose();  // φ cᵀ
  const Eigen::MatrixXcd anti = back * phi.adjoint();       // d φᴴ
  *half += causal * a + causal.conjugate() * b + anti * c + anti.conjugate() * e;
  if (derivatives == nullptr) return;
  auto d = [&](int i) { return derivatives->middleCols(i * l, l); };
  const int o = ModeOffset(r);
  auto by_mu = [&](Complex dmu) -> Eigen::MatrixXcd {
    return causal * (a2 * dmu) + causal.conjugate() * (b2 * std::conj(dmu)) +
           anti * (c2 * std::conj(dmu)) + anti.conjugate() * (e2 * dmu);
  };
  d(o) += by_mu(dmu_df);
  d(o + 1) += by_mu(dmu_dzeta);
  for (int k = 0, j = 0; k < l; ++k) {
    if (k == references_[r]) continue;
    // φ_k enters row k of φcᵀ and φ̄c̄ᵀ, and column k of dφᴴ and d̄φᵀ.
    d(o + 2 + 2 * j).row(k) += front.transpose() * a + front.adjoint() * b;
    d(o + 2 + 2 * j).col(k) += back * c + back.conjugate() * e;
    d(o + 3 + 2 * j).row(k) += kI * (front.transpose() * a - front.adjoint() * b);
    d(o + 3 + 2 * j).col(k) += kI * (back.conjugate() * e - back * c);
    ++j;
  }
  for (int k = 0; k < l; ++k) {
    d(o + 4 * l + 2 * k).col(k) = phi * a + phi.conjugate() * b;
    d(o + 4 * l + 2 * k + 1).col(k) = kI * (phi * a - phi.conjugate() * b);
    d(o + 6 * l + 2 * k).row(k) = phi.adjoint() * c + phi.transpose() * e;
    d(o + 6 * l + 2 * k + 1).row(k) = kI * (phi.adjoint() * c - phi.transpose() * e);
  }
}

void ModalSpectrumModel::EvaluateTwoTracks(const double* theta,
                                           const std::vector<Complex>& z,
                                           const std::vector<double>& f,
                                           const std::vector<double>& w,
                                           Eigen::MatrixXcd* s,
                                           Eigen::MatrixXcd* derivatives) const {
  const int l = channels_;
  // Per mode: μ, dμ/df, dμ/dζ, the shape and the participations u (front), v (rear).
  struct Mode {
    Complex mu, dmu_df, dmu_dzeta;
    Eigen::VectorXcd phi;
    Eigen::RowVector2cd u, v;
  };
  std::vector<Mode> mode(modes());
  for (int r = 0; r < modes(); ++r) {
    const double* q = theta + ModeOffset(r);
    const double omega = kTwoPi * q[0], zeta = q[1];
    const double root = std::sqrt(std::max(0.0, 1 - zeta * zeta));
    const Complex direction(-zeta, root);  // λ / ω
    Mode& m = mode[r];
    m.mu = std::exp(omega * direction / sample_rate_);
    m.dmu_df = m.mu * kTwoPi * direction / sample_rate_;
    m.dmu_dzeta =
        m.mu * omega * Complex(-1, -zeta / std::max(root, 1e-12)) / sample_rate_;
    m.phi = Shape(theta, r);
    const double* in = q + 2 * l;
    m.u << Complex(in[0], in[1]), Complex(in[2], in[3]);
    m.v << Complex(in[4], in[5]), Complex(in[6], in[7]);
  }
  const double* tails = theta + DelayedBackgroundOffset();  // E_m, F_m: l x 2 each
  // dS/dθ = D + Dᴴ with D = Σ_j w_j (dH/dθ)_j H_jᴴ. Each dH/dθ is a column or a row
  // times a scalar of f, so D is built from these weighted sums of rows of Hᴴ, 1 x l
  // each: per mode (with a = 1/(z - μ), b = 1/(z - μ̄), e = e^(-2πi f τ))
  //   0: a² β Hᴴ, 1: b² β̃ Hᴴ, 2: (a β + b β̃) Hᴴ, 3: (a β - b β̃) Hᴴ,
  //   4 + t: a Hᴴ(t), 6 + t: b Hᴴ(t), 8 + t: e a Hᴴ(t), 10 + t: e b Hᴴ(t);
  // then per background term m (p = (i f / f_ref)^m): p Hᴴ(t), p e Hᴴ(t).
  constexpr int kRowsPerMode = 12;
  const int tail_rows = kRowsPerMode * modes();
  Eigen::MatrixXcd sums;
  if (derivatives != nullptr) sums.setZero(tail_rows + 4 * background_terms_, l);
  Eigen::MatrixXcd h(l, 2), h_adjoint(2, l);
  for (size_t j = 0; j < z.size(); ++j) {
    const Complex delay = std::polar(1.0, -kTwoPi * f[j] * delay_s_);
    const Complex x(0, f[j] / reference_hz_);  // i f / f_ref
    h.setZero();
    for (const Mode& m : mode) {
      h += m.phi * (m.u + delay * m.v) / (z[j] - m.mu) +
           m.phi.conjugate() * (m.u.conjugate() + delay * m.v.conjugate()) /
               (z[j] - std::conj(m.mu));
    }
    Complex power(1);
    for (int t = 0; t < background_terms_; ++t, power *= x) {
      const double* e = tails + t * 4 * l;
      for (int i = 0; i < l; ++i) {
        for (int c = 0; c < 2; ++c)
          h(i, c) += power * (e[2 * i + c] + delay * e[2 * l + 2 * i + c]);
      }
    }
    h_adjoint = h.adjoint();
    *s += w[j] * h * h_adjoint;
    if (derivatives == nullptr) continue;
    for (int r = 0; r < modes(); ++r) {
      const Mode& m = mode[r];
      // 1/(z - μ), 1/(z - μ̄), and the same weighted (a kernel weight may be 0).
      const Complex a_bare = 1.0 / (z[j] - m.mu), b_bare = 1.0 / (z[j] - std::conj(m.mu));
      const Complex a = w[j] * a_bare, b = w[j] * b_bare;
      const Eigen::RowVectorXcd beta = (m.u + delay * m.v) * h_adjoint;
      const Eigen::RowVectorXcd mirror =
          (m.u.conjugate() + delay * m.v.conjugate()) * h_adjoint;
      auto row = [&](int k) { return sums.row(kRowsPerMode * r + k); };
      row(0) += (a * a_bare) * beta;
      row(1) += (b * b_bare) * mirror;
      row(2) += a * beta + b * mirror;
      row(3) += a * beta - b * mirror;
      for (int t = 0; t < 2; ++t) {
        row(4 + t) += a * h_adjoint.row(t);
        row(6 + t) += b * h_adjoint.row(t);
        row(8 + t) += (delay * a) * h_adjoint.row(t);
        row(10 + t) += (delay * b) * h_adjoint.row(t);
      }
    }
    power = w[j];
    for (int t = 0; t < background_terms_; ++t, power *= x) {
      for (int c = 0; c < 2; ++c) {
        sums.row(tail_rows + 4 * t + c) += power * h_adjoint.row(c);
        sums.row(tail_rows + 4 * t + 2 + c) += (power * delay) * h_adjoint.row(c);
      }
    }
  }
  if (derivatives == nullptr) return;
  auto put = [&](int a, const Eigen::MatrixXcd& d) {
    derivatives->middleCols(a * l, l) = d + d.adjoint();
  };
  Eigen::MatrixXcd d = Eigen::MatrixXcd::Zero(l, l);
  for (int r = 0; r < modes(); ++r) {
    const Mode& m = mode[r];
    const Eigen::VectorXcd& phi = m.phi;
    const Eigen::VectorXcd phi_bar = phi.conjugate();
    auto row = [&](int k) { return sums.row(kRowsPerMode * r + k); };
    const int o = ModeOffset(r);
    put(o, phi * row(0) * m.dmu_df + phi_bar * row(1) * std::conj(m.dmu_df));
    put(o + 1, phi * row(0) * m.dmu_dzeta + phi_bar * row(1) * std::conj(m.dmu_dzeta));
    for (int c = 0, k = 0; c < l; ++c) {
      if (c == references_[r]) continue;
      d.setZero();
      d.row(c) = row(2);
      put(o + 2 + 2 * k, d);
      d.row(c) = kI * row(3);
      put(o + 3 + 2 * k, d);
      ++k;
    }
    for (int t = 0; t < 2; ++t) {
      const int u = o + 2 * l + 2 * t, v = u + 4;
      put(u, phi * row(4 + t) + phi_bar * row(6 + t));
      put(u + 1, kI * (phi * row(4 + t) - phi_bar * row(6 + t)));
      put(v, phi * row(8 + t) + phi_bar * row(10 + t));
      put(v + 1, kI * (phi * row(8 + t) - phi_bar * row(10 + t)));
    }
  }
  for (int t = 0; t < background_terms_; ++t) {
    const int e = DelayedBackgroundOffset() + t * 4 * l;
    for (int i = 0; i < l; ++i) {
      for (int c = 0; c < 2; ++c) {
        d.setZero();
        d.row(i) = sums.row(tail_rows + 4 * t + c);
        put(e + 2 * i + c, d);
        d.row(i) = sums.row(tail_rows + 4 * t + 2 + c);
        put(e + 2 * l + 2 * i + c, d);
      }
    }
  }
}

ModalSpectrumResidual::ModalSpectrumResidual(ModalSpectrumModel model,
                                             CrossSpectrum measured)
    : model_(std::move(model)), measured_(std::move(measured)) {
  const int l = model_.channels();
  assert(measured_.matrices.empty() || measured_.matrices[0].rows() == l);
  set_num_residuals(bins() * l * l);
  mutable_parameter_block_sizes()->push_back(model_.num_parameters());
  whitening_.resize(bins());
  for (int k = 0; k < bins(); ++k) {
    Eigen::MatrixXcd w = Eigen::MatrixXcd::Identity(l, l);
    internal::Whitening(measured_.matrices[k], &w);
    whitening_[k] = internal::PackedWhitening(w);
  }
}

void ModalSpectrumResidual::Expected(const double* theta, int k, Eigen::MatrixXcd* s,
                                     Eigen::MatrixXcd* derivatives) const {
  // Bin k's kernel points are f_k + (j - half width) Δ/2.
  const int width = static_cast<int>(measured_.kernel.size()), half_width = width / 2;
  const double step = 0.5 * measured_.bin_width();
  std::vector<double> f(width);
  for (int j = 0; j < width; ++j)
    f[j] = measured_.frequencies[k] + (j - half_width) * step;
  model_.Evaluate(theta, f, measured_.kernel, s, derivatives);
}

std::vector<Eigen::MatrixXcd> ModalSpectrumResidual::ExpectedAll(
    const double* theta) const {
  std::vector<Eigen::MatrixXcd> s(bins());
  internal::ParallelFor(bins(), [&](int k) { Expected(theta, k, &s[k], nullptr); });
  return s;
}

bool ModalSpectrumResidual::Reweight(const double* theta) {
  const std::vector<Eigen::MatrixXcd> expected = ExpectedAll(theta);
  std::vector<Eigen::MatrixXcd> whitening(bins());
  for (int k = 0; k < bins(); ++k) {
    Eigen::MatrixXcd w;
    if (!internal::Whitening(expected[k], &w)) return false;
    whitening[k] = internal::PackedWhitening(w);
  }
  whitening_ = std::move(whitening);
  ++whitening_count_;
  return true;
}

double ModalSpectrumResidual::Deviance(const double* theta) const {
  const std::vector<Eigen::MatrixXcd> expected = ExpectedAll(theta);
  double deviance = 0;
  for (int k = 0; k < bins(); ++k) {
    const Eigen::LLT<Eigen::MatrixXcd> factor(expected[k]);
    if (factor.info() != Eigen::Success) return INFINITY;
    const Eigen::MatrixXcd l = factor.matrixL();
    deviance += 2 * l.diagonal().real().array().log().sum() +
                factor.solve(measured_.matrices[k]).trace().real();
  }
  return static_cast<double>(measured_.samples) / measured_.segment * deviance;
}

std::vector<Eigen::MatrixXcd> ModalSpectrumResidual::Misfit(const double* theta) const {
  std::vector<Eigen::MatrixXcd> misfit = ExpectedAll(theta);
  for (int k = 0; k < bins(); ++k) misfit[k] = measured_.matrices[k] - misfit[k];
  return misfit;
}

bool ModalSpectrumResidual::Evaluate(double const* const* parameters, double* residuals,
                                     double** jacobians) const {
  const bool jacobian = jacobians != nullptr && jacobians[0] != nullptr;
  const int l = model_.channels(), per_bin = l * l, p = model_.num_parameters();
  const double scale =
      std::sqrt(static_cast<double>(measured_.samples) / measured_.segment);
  internal::ParallelFor(bins(), [&](int k) {
    const Eigen::MatrixXcd& whiten = whitening_[k];
    Eigen::MatrixXcd s, derivatives;
    Expected(parameters[0], k, &s, jacobian ? &derivatives : nullptr);
    s = measured_.matrices[k] - s;
    const Eigen::VectorXcd whitened =
        whiten * Eigen::Map<const Eigen::VectorXcd>(s.data(), per_bin);
    internal::PackHermitianEntries(whitened.data(), l, scale, residuals + k * per_bin, 1);
    if (!jacobian) return;
    // The l x l derivative blocks side by side are, in memory, their vec()s as the
    // columns of an l² x p matrix: all are whitened by one product.
    const Eigen::MatrixXcd all =
        whiten * Eigen::Map<const Eigen::MatrixXcd>(derivatives.data(), per_bin, p);
    double* rows = jacobians[0] + static_cast<std::ptrdiff_t>(k) * per_bin * p;
    for (int a = 0; a < p; ++a) {
      internal::PackHermitianEntries(all.col(a).data(), l, -scale, rows + a, p);
    }
  });
  return true;
}

}  // namespace suspcal::internal
