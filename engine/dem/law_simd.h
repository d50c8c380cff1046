/* Body of the batched contact law for one SIMD width, included by step.c once
 * per instruction set with the V_* macros defined (V_W lanes of doubles).
 * The same IEEE operations in the same order as dem_law (no FMA), so every
 * lane's numbers equal the scalar law's. Expects b, cnt (a multiple of V_W),
 * paper and dt in scope. */
{
  const V_T one = V_SET1(1.0), half = V_SET1(0.5), zero = V_SET1(0.0),
            c43 = V_SET1(4.0 / 3.0), eight = V_SET1(8.0), vdt = V_SET1(dt);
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
    V_T sm = L(sm);
    V_T qi = V_DIV(one, V_MUL(sm, rs));
    V_T mstar = V_MUL(rs, qi);
    V_T rstar = V_MUL(V_MUL(V_MUL(ri, rj), sm), qi);
    V_T sra = V_SQRT(V_MUL(rstar, alpha));
    V_T ys = L(ys);
    V_T fel = V_MUL(V_MUL(V_MUL(c43, ys), sra), alpha);
    V_T vn = V_ADD(V_ADD(V_MUL(vr0, n0), V_MUL(vr1, n1)), V_MUL(vr2, n2));
    V_T cd = paper ? V_MUL(L(dmp), alpha)
                   : V_MUL(L(dmp), V_SQRT(V_MUL(V_MUL(V_MUL(c43, ys), mstar), sra)));
    V_T fn = V_SUB(fel, V_MUL(cd, vn));
    fn = V_SELECT(V_LT(fn, zero), zero, fn); /* no attraction */
    V_T vt0 = V_SUB(vr0, V_MUL(vn, n0)), vt1 = V_SUB(vr1, V_MUL(vn, n1)),
        vt2 = V_SUB(vr2, V_MUL(vn, n2));
    V_T s0 = L(s0), s1 = L(s1), s2 = L(s2);
    V_T sn = V_ADD(V_ADD(V_MUL(s0, n0), V_MUL(s1, n1)), V_MUL(s2, n2));
    s0 = V_ADD(V_SUB(s0, V_MUL(sn, n0)), V_MUL(vt0, vdt));
    s1 = V_ADD(V_SUB(s1, V_MUL(sn, n1)), V_MUL(vt1, vdt));
    s2 = V_ADD(V_SUB(s2, V_MUL(sn, n2)), V_MUL(vt2, vdt));
    V_T kt = V_MUL(V_MUL(eight, L(gs)), sra);
    V_T t2 = V_MUL(V_MUL(kt, kt), V_ADD(V_ADD(V_MUL(s0, s0), V_MUL(s1, s1)), V_MUL(s2, s2)));
    V_T lim = V_MUL(L(mu), fn);
    /* sliding: scale the spring back to the Coulomb limit; sticking lanes
     * divide 1 by 1 */
    V_T slide = V_GT(t2, V_MUL(lim, lim));
    V_T kc = V_DIV(V_SELECT(slide, lim, one), V_SELECT(slide, V_SQRT(t2), one));
    s0 = V_MUL(s0, kc), s1 = V_MUL(s1, kc), s2 = V_MUL(s2, kc);
    S(s0, s0), S(s1, s1), S(s2, s2);
    /* -fn n + kt s, written as kt s - fn n: the same rounding */
    V_T f0 = V_SUB(V_MUL(kt, s0), V_MUL(fn, n0)), f1 = V_SUB(V_MUL(kt, s1), V_MUL(fn, n1)),
        f2 = V_SUB(V_MUL(kt, s2), V_MUL(fn, n2));
    S(f0, f0), S(f1, f1), S(f2, f2);
    V_T cx = V_SUB(V_MUL(n1, f2), V_MUL(n2, f1)), cy = V_SUB(V_MUL(n2, f0), V_MUL(n0, f2)),
        cz = V_SUB(V_MUL(n0, f1), V_MUL(n1, f0));
    S(ti0, V_MUL(li, cx)), S(ti1, V_MUL(li, cy)), S(ti2, V_MUL(li, cz));
    S(tj0, V_MUL(lj, cx)), S(tj1, V_MUL(lj, cy)), S(tj2, V_MUL(lj, cz));
  }
#undef L
#undef S
}
