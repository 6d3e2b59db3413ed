// Rotations for W lanes, as the scalar laws compute them (geo.cpp's rotation, tmul, mul,
// body_rates), each product rounded on its own in Eigen's order of sums. Shared by the
// lane laws; included only by kernel_*.cpp (through kernel.hpp).
#pragma once

namespace quadbench::batch {
namespace {

template <class V>
struct Rotation {
  struct V3 {
    V x[3];
  };
  struct M3 {
    V a[3][3];
  };
  static V dot(const V* u, const V* v) { return u[0] * v[0] + u[1] * v[1] + u[2] * v[2]; }
  static V3 cross(const V* u, const V* v) {
    return {{u[1] * v[2] - u[2] * v[1], u[2] * v[0] - u[0] * v[2], u[0] * v[1] - u[1] * v[0]}};
  }
  // R = Rz(psi) Ry(theta) Rx(phi).
  static M3 rotation(const V& sphi, const V& cphi, const V& sth, const V& cth, const V& spsi,
                     const V& cpsi) {
    M3 R;
    R.a[0][0] = cpsi * cth;
    R.a[0][1] = cpsi * sth * sphi - spsi * cphi;
    R.a[0][2] = cpsi * sth * cphi + spsi * sphi;
    R.a[1][0] = spsi * cth;
    R.a[1][1] = spsi * sth * sphi + cpsi * cphi;
    R.a[1][2] = spsi * sth * cphi - cpsi * sphi;
    R.a[2][0] = -sth;
    R.a[2][1] = cth * sphi;
    R.a[2][2] = cth * cphi;
    return R;
  }
  // A^T B.
  static M3 tmul(const M3& A, const M3& B) {
    M3 C;
    for (int i = 0; i < 3; ++i)
      for (int k = 0; k < 3; ++k)
        C.a[i][k] = A.a[0][i] * B.a[0][k] + A.a[1][i] * B.a[1][k] + A.a[2][i] * B.a[2][k];
    return C;
  }
  // A v.
  static V3 mul(const M3& A, const V* v) {
    V3 o;
    for (int i = 0; i < 3; ++i) o.x[i] = A.a[i][0] * v[0] + A.a[i][1] * v[1] + A.a[i][2] * v[2];
    return o;
  }
  // p = phi' - psi' sin theta, q = theta' cos phi + psi' cos theta sin phi,
  // r = -theta' sin phi + psi' cos theta cos phi (out may alias the rates).
  static void body_rates(const V& sphi, const V& cphi, const V& sth, const V& cth, const V& dphi,
                         const V& dth, const V& dpsi, V* out) {
    const V p = dphi - sth * dpsi, q = cphi * dth + cth * sphi * dpsi,
            r = -sphi * dth + cth * cphi * dpsi;
    out[0] = p;
    out[1] = q;
    out[2] = r;
  }
};

}  // namespace
}  // namespace quadbench::batch
