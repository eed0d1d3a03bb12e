// Analytic contact mechanics of a rigid sphere on soft tissue: the references
// the MuJoCo tissue models are checked against (experiments/indentation.h,
// twin/palpation.h). SI units: N, m, Pa.
#ifndef RTW_HAPTICS_CONTACT_MECHANICS_H_
#define RTW_HAPTICS_CONTACT_MECHANICS_H_

namespace rtw::haptics {

// Force (N) of a rigid sphere of radius R (m) pressed to `depth` (m) into an
// elastic layer of thickness h (m), Young's modulus E (Pa) and Poisson ratio
// nu, bonded to a rigid base: Hertz, F = 4/3 E/(1 - nu^2) R^1/2 depth^3/2,
// times the thin-layer correction of Dimitriadis et al., "Determination of
// elastic moduli of thin layers of soft material using the atomic force
// microscope", Biophys. J. 82 (2002) 2798-2810, for a sample bonded to its
// substrate: a polynomial in chi = sqrt(R depth) / h with their
// nu-dependent coefficients alpha_0, beta_0. Valid for chi below about 1.
double BondedLayerForce(double young, double poisson, double radius, double thickness,
                        double depth);
// Hertz alone (half-space), same units.
double HertzForce(double young, double poisson, double radius, double depth);

}  // namespace rtw::haptics

#endif  // RTW_HAPTICS_CONTACT_MECHANICS_H_
