/* The contact law, the one source of it: Hertz normal force with damping
 * (calibrated: gamma sqrt(m* kn) alpha^(1/4), kn = 4/3 Y* sqrt(R*); paper:
 * kd alpha) and no attraction, Mindlin tangential spring kt = 8 G* sqrt(R*
 * alpha) whose history s is projected onto the current tangent plane,
 * advanced by vt dt and capped so that kt |s| <= mu fn. Included inside a
 * function body by every path: the scalar dem_law (dem_kernel.h, the walls
 * and tm_dem_contact), the portable batch loop and the SSE2 and AVX2 batch
 * loops (law_simd.h), each with its V_* operations (V_T a scalar or a vector
 * of doubles). The same IEEE operations in the same order (no FMA), so every
 * path's numbers are the same bits (tests/validation/dem/test_law.c).
 *
 * In scope before: V_T alpha, n0, n1, n2 (unit normal from i towards j or
 * the wall), vr0, vr1, vr2 (velocity of j's surface minus i's at the
 * contact), rstar, mstar, ys (Y*), gs (G*), mu, dmp (gamma or kd), s0, s1, s2
 * (history, updated here), vdt (dt); int paper. Defines: V_T fn, kt, f0, f1,
 * f2 (force on i). */
V_T sra = V_SQRT(V_MUL(rstar, alpha));
V_T fel = V_MUL(V_MUL(V_MUL(V_SET1(4.0 / 3.0), ys), sra), alpha);
V_T vn = V_ADD(V_ADD(V_MUL(vr0, n0), V_MUL(vr1, n1)), V_MUL(vr2, n2));
V_T cd = paper ? V_MUL(dmp, alpha)
               : V_MUL(dmp, V_SQRT(V_MUL(V_MUL(V_MUL(V_SET1(4.0 / 3.0), ys), mstar), sra)));
V_T fn = V_SUB(fel, V_MUL(cd, vn));
fn = V_SELECT(V_LT(fn, V_SET1(0.0)), V_SET1(0.0), fn); /* the dashpot cannot pull */
V_T vt0 = V_SUB(vr0, V_MUL(vn, n0)), vt1 = V_SUB(vr1, V_MUL(vn, n1)),
    vt2 = V_SUB(vr2, V_MUL(vn, n2));
/* the contact plane turns: project the spring back onto it. The length lost
 * per step is (angle turned)^2 / 2 of it, negligible at DEM steps, so it is
 * not restored (saves a square root and a division per contact). */
V_T sn = V_ADD(V_ADD(V_MUL(s0, n0), V_MUL(s1, n1)), V_MUL(s2, n2));
s0 = V_ADD(V_SUB(s0, V_MUL(sn, n0)), V_MUL(vt0, vdt));
s1 = V_ADD(V_SUB(s1, V_MUL(sn, n1)), V_MUL(vt1, vdt));
s2 = V_ADD(V_SUB(s2, V_MUL(sn, n2)), V_MUL(vt2, vdt));
V_T kt = V_MUL(V_MUL(V_SET1(8.0), gs), sra);
V_T t2 = V_MUL(V_MUL(kt, kt), V_ADD(V_ADD(V_MUL(s0, s0), V_MUL(s1, s1)), V_MUL(s2, s2)));
V_T lim = V_MUL(mu, fn);
/* sliding: the spring stretches no further than the Coulomb limit; sticking
 * lanes divide 1 by 1 */
V_T slide = V_GT(t2, V_MUL(lim, lim));
V_T kc = V_DIV(V_SELECT(slide, lim, V_SET1(1.0)), V_SELECT(slide, V_SQRT(t2), V_SET1(1.0)));
s0 = V_MUL(s0, kc), s1 = V_MUL(s1, kc), s2 = V_MUL(s2, kc);
/* -fn n + kt s, written as kt s - fn n: the same rounding */
V_T f0 = V_SUB(V_MUL(kt, s0), V_MUL(fn, n0)), f1 = V_SUB(V_MUL(kt, s1), V_MUL(fn, n1)),
    f2 = V_SUB(V_MUL(kt, s2), V_MUL(fn, n2));
