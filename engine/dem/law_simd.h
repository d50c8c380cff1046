/* Body of the batched pair law for one lane width, included by step.c once
 * per instruction set (and once for the portable scalar loop) with the V_*
 * macros defined (V_W lanes of doubles): the pair geometry, then the law of
 * law_core.h, then the torques. Expects b, cnt (a multiple of V_W), paper
 * and dt in scope. */
{
  const V_T one = V_SET1(1.0), half = V_SET1(0.5), vdt = V_SET1(dt);
#define L(a) V_LOAD(b->a + q)
#define S(a, v) V_STORE(b->a + q, v)
  for (int q = 0; q < cnt; q += V_W) {
    V_T dist = V_SQRT(L(d2)), id = V_DIV(one, dist);
    V_T n0 = V_MUL(L(dx), id), n1 = V_MUL(L(dy), id), n2 = V_MUL(L(dz), id);
    V_T ri = L(ri), rj = L(rj), rs = V_ADD(ri, rj);
    V_T alpha = V_SUB(rs, dist), ha = V_MUL(half, alpha);
    V_T li = V_SUB(ri, ha), lj = V_SUB(rj, ha);
    V_T ax = V_ADD(V_MUL(li, L(oix)), V_MUL(lj, L(ojx))),
        ay = V_ADD(V_MUL(li, L(oiy)), V_MUL(lj, L(ojy))),
        az = V_ADD(V_MUL(li, L(oiz)), V_MUL(lj, L(ojz)));
    V_T vr0 = V_SUB(L(vx), V_SUB(V_MUL(ay, n2), V_MUL(az, n1))),
        vr1 = V_SUB(L(vy), V_SUB(V_MUL(az, n0), V_MUL(ax, n2))),
        vr2 = V_SUB(L(vz), V_SUB(V_MUL(ax, n1), V_MUL(ay, n0)));
    /* m* = 1/(1/mi + 1/mj) and R* = ri rj / (ri + rj) with one division */
    V_T sm = L(sm);
    V_T qi = V_DIV(one, V_MUL(sm, rs));
    V_T mstar = V_MUL(rs, qi);
    V_T rstar = V_MUL(V_MUL(V_MUL(ri, rj), sm), qi);
    V_T ys = L(ys), gs = L(gs), mu = L(mu), dmp = L(dmp);
    V_T s0 = L(s0), s1 = L(s1), s2 = L(s2);
#include "law_core.h"
    S(s0, s0), S(s1, s1), S(s2, s2);
    S(f0, f0), S(f1, f1), S(f2, f2);
    /* torque: l n x f on both (see dem.h) */
    V_T cx = V_SUB(V_MUL(n1, f2), V_MUL(n2, f1)), cy = V_SUB(V_MUL(n2, f0), V_MUL(n0, f2)),
        cz = V_SUB(V_MUL(n0, f1), V_MUL(n1, f0));
    S(ti0, V_MUL(li, cx)), S(ti1, V_MUL(li, cy)), S(ti2, V_MUL(li, cz));
    S(tj0, V_MUL(lj, cx)), S(tj1, V_MUL(lj, cy)), S(tj2, V_MUL(lj, cz));
  }
#undef L
#undef S
}
