#pragma once
// Second-order systems (Section VI-B, Table I): a position constraint k(p) <= 0 for p'' = u is
// turned into k*(p, v) = zeta k(p) + J_k(p) v <= 0 on the state [p; v], with zeta(k) = gain * k
// (class K). Used with AccelerationControlledSystem, the first-order machinery then gives
// J_u = [J_k G, A] and psi = J_k f + (J_zeta J_k + grad_p(J_k v)) v, as in Table I.

#include "atacom/constraint_set.hpp"

namespace airhockey::atacom {

/// A set on [p; v] (q_dim 2 n) from a set on p (q_dim n, z_dim must be 0). The term
/// grad_p(J_k v) is a central finite difference of J_k along each coordinate (step fd_step).
/// Slack settings of each block carry over. Throws std::invalid_argument for zeta_gain <= 0,
/// fd_step <= 0, or a set with uncontrollable state.
ConstraintSet second_order_constraints(const ConstraintSet& position_set, double zeta_gain,
                                       double fd_step = 1e-6);

}  // namespace airhockey::atacom
