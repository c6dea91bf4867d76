//! Dormand-Prince 8(5,3) with the 7th-order continuous extension: Hairer's DOP853
//! (Hairer, Norsett & Wanner, "Solving ODEs I", II.5 and II.10; coefficients as in their
//! DOP853 code and in SciPy's `dop853_coefficients.py`). Twelve stages per step; the
//! last evaluation, f at the step's end, is the first stage of the next step (FSAL). The
//! error estimate combines the embedded 5th- and 3rd-order solutions as DOP853 does.
//!
//! The dense output costs three more evaluations, so a step makes it only when asked
//! ([`Dop853::make_dense`]): the driver asks only for the steps it samples, locates an
//! event in or searches for a peak in.

// The coefficients are written with the digits Hairer's code publishes, so they can be
// checked against it; the compiler rounds them to f64.
#![allow(clippy::excessive_precision)]

use std::cell::OnceCell;

use nalgebra::SVector;

use super::control::attempt_size;
use super::control::Tolerances;
use super::stepper::StepFailure;
use super::stepper::{DenseStep, Ode, StageFn, Stages, StepControl, Stepper};

type V<const N: usize> = SVector<f64, N>;

/// Stages of a step (the 13th evaluation is f at its end, the next step's first).
const S: usize = 12;

/// Nodes c_i of the 12 stages and the 3 dense-output stages (c_12 = 1 is the step's end).
const C: [f64; 16] = [
    0.0,
    0.526001519587677318785587544488e-01,
    0.789002279381515978178381316732e-01,
    0.118350341907227396726757197510,
    0.281649658092772603273242802490,
    0.333333333333333333333333333333,
    0.25,
    0.307692307692307692307692307692,
    0.651282051282051282051282051282,
    0.6,
    0.857142857142857142857142857142,
    1.0,
    1.0,
    0.1,
    0.2,
    0.777777777777777777777777777778,
];

/// Coupling coefficients a_ij (row i: stage i's state y + h sum_j a_ij k_j); row 12 is
/// the 8th-order solution's weights b_j, rows 13-15 the dense-output stages'.
const A: [[f64; 16]; 16] = {
    let mut a = [[0.0; 16]; 16];
    a[1][0] = 5.26001519587677318785587544488e-2;

    a[2][0] = 1.97250569845378994544595329183e-2;
    a[2][1] = 5.91751709536136983633785987549e-2;

    a[3][0] = 2.95875854768068491816892993775e-2;
    a[3][2] = 8.87627564304205475450678981324e-2;

    a[4][0] = 2.41365134159266685502369798665e-1;
    a[4][2] = -8.84549479328286085344864962717e-1;
    a[4][3] = 9.24834003261792003115737966543e-1;

    a[5][0] = 3.7037037037037037037037037037e-2;
    a[5][3] = 1.70828608729473871279604482173e-1;
    a[5][4] = 1.25467687566822425016691814123e-1;

    a[6][0] = 3.7109375e-2;
    a[6][3] = 1.70252211019544039314978060272e-1;
    a[6][4] = 6.02165389804559606850219397283e-2;
    a[6][5] = -1.7578125e-2;

    a[7][0] = 3.70920001185047927108779319836e-2;
    a[7][3] = 1.70383925712239993810214054705e-1;
    a[7][4] = 1.07262030446373284651809199168e-1;
    a[7][5] = -1.53194377486244017527936158236e-2;
    a[7][6] = 8.27378916381402288758473766002e-3;

    a[8][0] = 6.24110958716075717114429577812e-1;
    a[8][3] = -3.36089262944694129406857109825;
    a[8][4] = -8.68219346841726006818189891453e-1;
    a[8][5] = 2.75920996994467083049415600797e1;
    a[8][6] = 2.01540675504778934086186788979e1;
    a[8][7] = -4.34898841810699588477366255144e1;

    a[9][0] = 4.77662536438264365890433908527e-1;
    a[9][3] = -2.48811461997166764192642586468;
    a[9][4] = -5.90290826836842996371446475743e-1;
    a[9][5] = 2.12300514481811942347288949897e1;
    a[9][6] = 1.52792336328824235832596922938e1;
    a[9][7] = -3.32882109689848629194453265587e1;
    a[9][8] = -2.03312017085086261358222928593e-2;

    a[10][0] = -9.3714243008598732571704021658e-1;
    a[10][3] = 5.18637242884406370830023853209;
    a[10][4] = 1.09143734899672957818500254654;
    a[10][5] = -8.14978701074692612513997267357;
    a[10][6] = -1.85200656599969598641566180701e1;
    a[10][7] = 2.27394870993505042818970056734e1;
    a[10][8] = 2.49360555267965238987089396762;
    a[10][9] = -3.0467644718982195003823669022;

    a[11][0] = 2.27331014751653820792359768449;
    a[11][3] = -1.05344954667372501984066689879e1;
    a[11][4] = -2.00087205822486249909675718444;
    a[11][5] = -1.79589318631187989172765950534e1;
    a[11][6] = 2.79488845294199600508499808837e1;
    a[11][7] = -2.85899827713502369474065508674;
    a[11][8] = -8.87285693353062954433549289258;
    a[11][9] = 1.23605671757943030647266201528e1;
    a[11][10] = 6.43392746015763530355970484046e-1;

    a[12][0] = 5.42937341165687622380535766363e-2;
    a[12][5] = 4.45031289275240888144113950566;
    a[12][6] = 1.89151789931450038304281599044;
    a[12][7] = -5.8012039600105847814672114227;
    a[12][8] = 3.1116436695781989440891606237e-1;
    a[12][9] = -1.52160949662516078556178806805e-1;
    a[12][10] = 2.01365400804030348374776537501e-1;
    a[12][11] = 4.47106157277725905176885569043e-2;

    a[13][0] = 5.61675022830479523392909219681e-2;
    a[13][6] = 2.53500210216624811088794765333e-1;
    a[13][7] = -2.46239037470802489917441475441e-1;
    a[13][8] = -1.24191423263816360469010140626e-1;
    a[13][9] = 1.5329179827876569731206322685e-1;
    a[13][10] = 8.20105229563468988491666602057e-3;
    a[13][11] = 7.56789766054569976138603589584e-3;
    a[13][12] = -8.298e-3;

    a[14][0] = 3.18346481635021405060768473261e-2;
    a[14][5] = 2.83009096723667755288322961402e-2;
    a[14][6] = 5.35419883074385676223797384372e-2;
    a[14][7] = -5.49237485713909884646569340306e-2;
    a[14][10] = -1.08347328697249322858509316994e-4;
    a[14][11] = 3.82571090835658412954920192323e-4;
    a[14][12] = -3.40465008687404560802977114492e-4;
    a[14][13] = 1.41312443674632500278074618366e-1;

    a[15][0] = -4.28896301583791923408573538692e-1;
    a[15][5] = -4.69762141536116384314449447206;
    a[15][6] = 7.68342119606259904184240953878;
    a[15][7] = 4.06898981839711007970213554331;
    a[15][8] = 3.56727187455281109270669543021e-1;
    a[15][12] = -1.39902416515901462129418009734e-3;
    a[15][13] = 2.9475147891527723389556272149;
    a[15][14] = -9.15095847217987001081870187138;
    a
};

/// The 8th-order solution minus the embedded 5th-order one.
const E5: [f64; S] = [
    0.1312004499419488073250102996e-1,
    0.0,
    0.0,
    0.0,
    0.0,
    -0.1225156446376204440720569753e+1,
    -0.4957589496572501915214079952,
    0.1664377182454986536961530415e+1,
    -0.3503288487499736816886487290,
    0.3341791187130174790297318841,
    0.8192320648511571246570742613e-1,
    -0.2235530786388629525884427845e-1,
];

/// The 8th-order solution minus the embedded 3rd-order one: b_j less these three weights.
const E3: [f64; S] = {
    let mut e = [0.0; S];
    let mut j = 0;
    while j < S {
        e[j] = A[12][j];
        j += 1;
    }
    e[0] -= 0.244094488188976377952755905512;
    e[8] -= 0.733846688281611857341361741547;
    e[11] -= 0.220588235294117647058823529412e-1;
    e
};

/// The dense output's coefficients 4-7 over all 16 stages (the first three follow from
/// y0, y1, f0 and f1).
const DENSE: [[f64; 16]; 4] = {
    let mut d = [[0.0; 16]; 4];
    d[0][0] = -0.84289382761090128651353491142e+1;
    d[0][5] = 0.56671495351937776962531783590;
    d[0][6] = -0.30689499459498916912797304727e+1;
    d[0][7] = 0.23846676565120698287728149680e+1;
    d[0][8] = 0.21170345824450282767155149946e+1;
    d[0][9] = -0.87139158377797299206789907490;
    d[0][10] = 0.22404374302607882758541771650e+1;
    d[0][11] = 0.63157877876946881815570249290;
    d[0][12] = -0.88990336451333310820698117400e-1;
    d[0][13] = 0.18148505520854727256656404962e+2;
    d[0][14] = -0.91946323924783554000451984436e+1;
    d[0][15] = -0.44360363875948939664310572000e+1;

    d[1][0] = 0.10427508642579134603413151009e+2;
    d[1][5] = 0.24228349177525818288430175319e+3;
    d[1][6] = 0.16520045171727028198505394887e+3;
    d[1][7] = -0.37454675472269020279518312152e+3;
    d[1][8] = -0.22113666853125306036270938578e+2;
    d[1][9] = 0.77334326684722638389603898808e+1;
    d[1][10] = -0.30674084731089398182061213626e+2;
    d[1][11] = -0.93321305264302278729567221706e+1;
    d[1][12] = 0.15697238121770843886131091075e+2;
    d[1][13] = -0.31139403219565177677282850411e+2;
    d[1][14] = -0.93529243588444783865713862664e+1;
    d[1][15] = 0.35816841486394083752465898540e+2;

    d[2][0] = 0.19985053242002433820987653617e+2;
    d[2][5] = -0.38703730874935176555105901742e+3;
    d[2][6] = -0.18917813819516756882830838328e+3;
    d[2][7] = 0.52780815920542364900561016686e+3;
    d[2][8] = -0.11573902539959630126141871134e+2;
    d[2][9] = 0.68812326946963000169666922661e+1;
    d[2][10] = -0.10006050966910838403183860980e+1;
    d[2][11] = 0.77771377980534432092869265740;
    d[2][12] = -0.27782057523535084065932004339e+1;
    d[2][13] = -0.60196695231264120758267380846e+2;
    d[2][14] = 0.84320405506677161018159903784e+2;
    d[2][15] = 0.11992291136182789328035130030e+2;

    d[3][0] = -0.25693933462703749003312586129e+2;
    d[3][5] = -0.15418974869023643374053993627e+3;
    d[3][6] = -0.23152937917604549567536039109e+3;
    d[3][7] = 0.35763911791061412378285349910e+3;
    d[3][8] = 0.93405324183624310003907691704e+2;
    d[3][9] = -0.37458323136451633156875139351e+2;
    d[3][10] = 0.10409964950896230045147246184e+3;
    d[3][11] = 0.29840293426660503123344363579e+2;
    d[3][12] = -0.43533456590011143754432175058e+2;
    d[3][13] = 0.96324553959188282948394950600e+2;
    d[3][14] = -0.39177261675615439165231486172e+2;
    d[3][15] = -0.14972683625798562581422125276e+3;
    d
};

/// The sum of a_j k_j over the first `upto` stages with a_j != 0, first `d` components
/// only: the dense output's stages and coefficients (the step's own stages are written
/// out term by term in [`Dop853::step`]).
#[inline(always)]
fn combine<const N: usize>(a: &[f64; 16], k: &[V<N>; 16], upto: usize, d: usize) -> V<N> {
    let mut s = V::<N>::zeros();
    for (j, kj) in k.iter().enumerate().take(upto) {
        if a[j] != 0.0 {
            for i in 0..d {
                s[i] += a[j] * kj[i];
            }
        }
    }
    s
}

/// x^(1/8) as three square roots (the step-size rule's 1/(order + 1) power; a third of
/// `powf`'s cost, within 2 ulp of it).
#[inline]
fn eighth_root(x: f64) -> f64 {
    x.sqrt().sqrt().sqrt()
}

/// One accepted step: its stages, and (once [`Dop853::make_dense`] has run) the
/// coefficients of its 7th-order continuous extension on [t0, t0 + h].
#[derive(Debug, Clone)]
pub struct Dop853Step<const N: usize> {
    pub t0: f64,
    pub h: f64,
    pub y0: V<N>,
    pub y1: V<N>,
    /// The 12 stages and f(y1) as the 13th.
    k: [V<N>; 13],
    /// The extension's coefficients (Hairer's rcont1-8, without y0), once made: a cell,
    /// so that the driver completes a step it holds by shared reference.
    dense: OnceCell<[V<N>; 7]>,
}

impl<const N: usize> Dop853Step<N> {
    pub fn t1(&self) -> f64 {
        self.t0 + self.h
    }
    /// Derivative at the start of the step (its first stage).
    pub fn f0(&self) -> &V<N> {
        &self.k[0]
    }
    /// Derivative at the end of the step (the next step's first stage).
    pub fn f1(&self) -> &V<N> {
        &self.k[S]
    }
    /// Whether the continuous extension is made.
    pub fn is_dense(&self) -> bool {
        self.dense.get().is_some()
    }

    /// State at time t in [t0, t0 + h] from the 7th-order continuous extension (made by
    /// [`Dop853::make_dense`] first).
    #[inline]
    pub fn eval(&self, t: f64) -> V<N> {
        let s = (t - self.t0) / self.h;
        let s1 = 1.0 - s;
        let r = self
            .dense
            .get()
            .expect("DOP853 step evaluated before make_dense");
        // Hairer's contd8: y0 + s (r0 + s1 (r1 + s (r2 + s1 (r3 + s (r4 + s1 (r5 + s r6)))))).
        self.y0
            + (r[0] + (r[1] + (r[2] + (r[3] + (r[4] + (r[5] + r[6] * s) * s1) * s) * s1) * s) * s1)
                * s
    }
}

/// Adaptive DOP853 stepper. Call [`Dop853::reset`] after any discontinuity of the
/// right-hand side, then [`Dop853::step`] repeatedly.
///
/// As with [`crate::numerics::dopri5::Dopri5`], the right-hand side reads only the state's first `D`
/// components; the inner stages are formed for those only, while y1, the error estimate
/// and the dense output cover all N.
#[derive(Debug, Clone)]
pub struct Dop853<const N: usize, const D: usize = N> {
    pub tol: Tolerances<N>,
    /// Largest step allowed (s).
    pub max_step: f64,
    /// Smallest step allowed before the stepper reports failure (s).
    pub min_step: f64,
    h: f64,
    f0: Option<V<N>>,
    pub accepted: usize,
    pub rejected: usize,
    pub evaluations: usize,
}

impl<const N: usize, const D: usize> Dop853<N, D> {
    pub fn new(tol: Tolerances<N>, max_step: f64) -> Self {
        assert!(D <= N, "read part larger than the state");
        Dop853 {
            tol,
            max_step,
            min_step: 1e-14,
            h: 0.0,
            f0: None,
            accepted: 0,
            rejected: 0,
            evaluations: 0,
        }
    }

    /// Forget the FSAL stage and pick a new first step at the next call (after a switch).
    pub fn reset(&mut self) {
        self.f0 = None;
    }

    /// The step size the next call starts from (0 before the first step).
    pub fn next_step_size(&self) -> f64 {
        self.h
    }

    /// DOP853's error measure of a step: the 5th-order estimate's RMS, corrected by the
    /// 3rd-order one's (err5^2 / sqrt(err5^2 + 0.01 err3^2), Hairer's `dop853` `err`).
    #[inline]
    fn error(&self, y0: &V<N>, y1: &V<N>, k: &[V<N>; S + 1], h: f64) -> f64 {
        let mut e5 = V::<N>::zeros();
        let mut e3 = V::<N>::zeros();
        for j in 0..S {
            if E5[j] != 0.0 {
                e5 += k[j] * E5[j];
            }
            if E3[j] != 0.0 {
                e3 += k[j] * E3[j];
            }
        }
        // The norms with h = 1: the mean squares of e/sc.
        let (n5, n3) = self.tol.err_mean_squares(y0, y1, &e5, &e3);
        if n5 == 0.0 && n3 == 0.0 {
            return 0.0;
        }
        h.abs() * n5 / (n5 + 0.01 * n3).sqrt()
    }

    /// Takes one accepted step from (t, y), no further than `t_end`. The step's dense
    /// output is not made yet ([`Dop853::make_dense`]).
    pub fn step<F: StageFn<N>>(
        &mut self,
        f: &mut F,
        t: f64,
        y: &V<N>,
        t_end: f64,
    ) -> Result<Dop853Step<N>, StepFailure> {
        let k1 = match self.f0 {
            Some(k) => k,
            None => {
                let k = f.end(t, y);
                self.evaluations += 1;
                self.h = self.tol.initial_step(8, self.max_step, f, t, y, &k);
                self.evaluations += 1;
                k
            }
        };
        let mut k = [V::<N>::zeros(); S + 1];
        k[0] = k1;
        let mut h = self.h.min(self.max_step);
        loop {
            let last;
            (h, last) = attempt_size(t, h, t_end, self.min_step)?;
            let mut z = *y;
            // The stages, written out over the tableau's nonzero entries (each state the
            // sum over the earlier stages, the newest last, times h).
            for i in 0..D {
                z[i] = y[i] + (k[0][i] * A[1][0]) * h;
            }
            k[1] = f.stage(t + C[1] * h, &z);
            for i in 0..D {
                z[i] = y[i] + (k[0][i] * A[2][0] + k[1][i] * A[2][1]) * h;
            }
            k[2] = f.stage(t + C[2] * h, &z);
            for i in 0..D {
                z[i] = y[i] + (k[0][i] * A[3][0] + k[2][i] * A[3][2]) * h;
            }
            k[3] = f.stage(t + C[3] * h, &z);
            for i in 0..D {
                z[i] = y[i] + (k[0][i] * A[4][0] + k[2][i] * A[4][2] + k[3][i] * A[4][3]) * h;
            }
            k[4] = f.stage(t + C[4] * h, &z);
            for i in 0..D {
                z[i] = y[i] + (k[0][i] * A[5][0] + k[3][i] * A[5][3] + k[4][i] * A[5][4]) * h;
            }
            k[5] = f.stage(t + C[5] * h, &z);
            for i in 0..D {
                z[i] = y[i]
                    + (k[0][i] * A[6][0]
                        + k[3][i] * A[6][3]
                        + k[4][i] * A[6][4]
                        + k[5][i] * A[6][5])
                        * h;
            }
            k[6] = f.stage(t + C[6] * h, &z);
            for i in 0..D {
                z[i] = y[i]
                    + (k[0][i] * A[7][0]
                        + k[3][i] * A[7][3]
                        + k[4][i] * A[7][4]
                        + k[5][i] * A[7][5]
                        + k[6][i] * A[7][6])
                        * h;
            }
            k[7] = f.stage(t + C[7] * h, &z);
            for i in 0..D {
                z[i] = y[i]
                    + (k[0][i] * A[8][0]
                        + k[3][i] * A[8][3]
                        + k[4][i] * A[8][4]
                        + k[5][i] * A[8][5]
                        + k[6][i] * A[8][6]
                        + k[7][i] * A[8][7])
                        * h;
            }
            k[8] = f.stage(t + C[8] * h, &z);
            for i in 0..D {
                z[i] = y[i]
                    + (k[0][i] * A[9][0]
                        + k[3][i] * A[9][3]
                        + k[4][i] * A[9][4]
                        + k[5][i] * A[9][5]
                        + k[6][i] * A[9][6]
                        + k[7][i] * A[9][7]
                        + k[8][i] * A[9][8])
                        * h;
            }
            k[9] = f.stage(t + C[9] * h, &z);
            for i in 0..D {
                z[i] = y[i]
                    + (k[0][i] * A[10][0]
                        + k[3][i] * A[10][3]
                        + k[4][i] * A[10][4]
                        + k[5][i] * A[10][5]
                        + k[6][i] * A[10][6]
                        + k[7][i] * A[10][7]
                        + k[8][i] * A[10][8]
                        + k[9][i] * A[10][9])
                        * h;
            }
            k[10] = f.stage(t + C[10] * h, &z);
            for i in 0..D {
                z[i] = y[i]
                    + (k[0][i] * A[11][0]
                        + k[3][i] * A[11][3]
                        + k[4][i] * A[11][4]
                        + k[5][i] * A[11][5]
                        + k[6][i] * A[11][6]
                        + k[7][i] * A[11][7]
                        + k[8][i] * A[11][8]
                        + k[9][i] * A[11][9]
                        + k[10][i] * A[11][10])
                        * h;
            }
            k[11] = f.stage(t + C[11] * h, &z);
            let mut y1 = *y;
            for i in 0..N {
                y1[i] = y[i]
                    + (k[0][i] * A[12][0]
                        + k[5][i] * A[12][5]
                        + k[6][i] * A[12][6]
                        + k[7][i] * A[12][7]
                        + k[8][i] * A[12][8]
                        + k[9][i] * A[12][9]
                        + k[10][i] * A[12][10]
                        + k[11][i] * A[12][11])
                        * h;
            }
            self.evaluations += S - 1;
            let err = self.error(y, &y1, &k, h);
            if err <= 1.0 || !err.is_finite() && h <= self.min_step {
                k[S] = f.end(t + h, &y1);
                self.evaluations += 1;
                // Accepted: Hairer's factor limits for DOP853 (1/3 to 6).
                let fac = if err == 0.0 {
                    6.0
                } else {
                    (0.9 / eighth_root(err)).clamp(1.0 / 3.0, 6.0)
                };
                self.accepted += 1;
                if !last {
                    self.h = (h * fac).min(self.max_step);
                }
                self.f0 = Some(k[S]);
                return Ok(Dop853Step {
                    t0: t,
                    h,
                    y0: *y,
                    y1,
                    k,
                    dense: OnceCell::new(),
                });
            }
            self.rejected += 1;
            let fac = if err.is_finite() {
                (0.9 / eighth_root(err)).clamp(0.1, 0.9)
            } else {
                0.1
            };
            h *= fac;
            if h < self.min_step {
                return Err(StepFailure { t, h });
            }
        }
    }

    /// Makes the step's 7th-order continuous extension: three more evaluations of `f`
    /// (once per step; nothing after the first call).
    pub fn make_dense<F: StageFn<N>>(&mut self, f: &mut F, st: &Dop853Step<N>) {
        if st.is_dense() {
            return;
        }
        let (t, h, y) = (st.t0, st.h, st.y0);
        let mut k = [V::<N>::zeros(); 16];
        k[..=S].copy_from_slice(&st.k);
        for s in S + 1..16 {
            let dz = combine(&A[s], &k, s, N);
            k[s] = f.stage(t + C[s] * h, &(y + dz * h));
        }
        self.evaluations += 3;
        let dy = st.y1 - st.y0;
        let bspl = k[0] * h - dy;
        let mut r = [V::<N>::zeros(); 7];
        r[0] = dy;
        r[1] = bspl;
        r[2] = dy - k[S] * h - bspl;
        for (m, d) in DENSE.iter().enumerate() {
            r[3 + m] = combine(d, &k, 16, N) * h;
        }
        let _ = st.dense.set(r);
    }
}

// The driver's traits (stepper.rs) for this method.

impl<const N: usize> DenseStep<N> for Dop853Step<N> {
    fn t0(&self) -> f64 {
        self.t0
    }
    fn t1(&self) -> f64 {
        Dop853Step::t1(self)
    }
    fn y0(&self) -> &V<N> {
        &self.y0
    }
    fn y1(&self) -> &V<N> {
        &self.y1
    }
    fn f0(&self) -> &V<N> {
        Dop853Step::f0(self)
    }
    fn f1(&self) -> &V<N> {
        Dop853Step::f1(self)
    }
    #[inline]
    fn eval(&self, t: f64) -> V<N> {
        Dop853Step::eval(self, t)
    }
}

impl<const N: usize, const D: usize, P: Ode<N> + ?Sized> Stepper<N, P> for Dop853<N, D> {
    #[inline]
    fn step(&mut self, p: &P, t: f64, y: &V<N>, t_end: f64) -> Result<Dop853Step<N>, StepFailure> {
        Dop853::step(self, &mut Stages(p), t, y, t_end)
    }
    #[inline]
    fn make_dense(&mut self, p: &P, step: &Dop853Step<N>) {
        Dop853::make_dense(self, &mut Stages(p), step)
    }
}

impl<const N: usize, const D: usize> StepControl<N> for Dop853<N, D> {
    type Step = Dop853Step<N>;
    const LAZY_DENSE: bool = true;
    fn reset(&mut self) {
        Dop853::reset(self)
    }
    fn accepted(&self) -> usize {
        self.accepted
    }
    fn next_step_size(&self) -> f64 {
        Dop853::next_step_size(self)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::accuracy::within;

    fn oscillator() -> impl FnMut(f64, &V<2>) -> V<2> {
        |_t: f64, y: &V<2>| V::<2>::new(y[1], -y[0])
    }

    /// Harmonic oscillator over 10 s: the end and the dense output (at two points in
    /// every step) stay on the exact circle to the tolerance, the global error falls with
    /// the tolerance, and the number of steps grows as an 8th-order method's.
    #[test]
    fn oscillator_accuracy_and_dense_output() {
        let mut errs = vec![];
        let mut steps = vec![];
        // The global and the dense errors in units of rtol: the worst of the tolerances.
        let (mut global, mut dense): (f64, f64) = (0.0, 0.0);
        for &rtol in &[1e-6, 1e-8, 1e-10, 1e-12] {
            let tol = Tolerances {
                rtol,
                atol: V::<2>::repeat(rtol),
            };
            let mut s = Dop853::<2>::new(tol, 10.0);
            let mut f = oscillator();
            let (mut t, mut y) = (0.0, V::<2>::new(1.0, 0.0));
            let mut worst_dense: f64 = 0.0;
            while t < 10.0 {
                let st = s.step(&mut f, t, &y, 10.0).unwrap();
                assert!(!st.is_dense());
                s.make_dense(&mut f, &st);
                for frac in [0.37, 0.81] {
                    let tm = st.t0 + frac * st.h;
                    let ym = st.eval(tm);
                    worst_dense = worst_dense
                        .max((ym[0] - tm.cos()).abs())
                        .max((ym[1] + tm.sin()).abs());
                }
                t = st.t1();
                y = st.y1;
            }
            let e = (y[0] - 10f64.cos()).abs().max((y[1] + 10f64.sin()).abs());
            global = global.max(e / rtol);
            dense = dense.max(worst_dense / rtol);
            errs.push(e);
            steps.push(s.accepted);
        }
        // Measured: 1.5 and 3.5 rtol at most; each 100x tighter rtol takes the error down
        // by 100x (ratio 0.010 at most).
        within("global error at t = 10 (of rtol)", global, 15.0);
        within("dense output error (of rtol)", dense, 35.0);
        let fall = errs.windows(2).map(|w| w[1] / w[0]).fold(0.0, f64::max);
        within(
            "global error ratio per 100x tighter rtol, largest",
            fall,
            0.1,
        );
        // 8th order: the steps grow by 10^(1/8) ~ 1.33 per decade of tolerance (DOPRI5:
        // 10^(1/5) ~ 1.58); two decades from 1e-8 to 1e-10 then 1e-12.
        for w in steps[1..].windows(2) {
            let r = w[1] as f64 / w[0] as f64;
            assert!((1.5..2.2).contains(&r), "steps {steps:?}");
        }
    }

    /// The continuous extension meets the step at both ends with the step's own values
    /// and slopes (y0, y1, f0 = f(y0), f1 = f(y1)): the peak search's rate gate and the
    /// event search rely on it.
    #[test]
    fn dense_output_matches_the_step_at_its_ends() {
        let tol = Tolerances {
            rtol: 1e-9,
            atol: V::<2>::repeat(1e-9),
        };
        let mut s = Dop853::<2>::new(tol, 1.0);
        let mut f = |_t: f64, y: &V<2>| V::<2>::new(y[1], -y[0] - 0.3 * y[1] * y[1].abs());
        let y0 = V::<2>::new(1.0, 0.5);
        let st = s.step(&mut f, 0.0, &y0, 10.0).unwrap();
        s.make_dense(&mut f, &st);
        let apart = |a: &V<2>, b: &V<2>| (a - b).amax();
        within(
            "dense output at t0 against y0",
            apart(&st.eval(st.t0), &st.y0),
            2e-15,
        );
        within(
            "dense output at t1 against y1",
            apart(&st.eval(st.t1()), &st.y1),
            2e-15,
        );
        assert_eq!(*st.f0(), f(0.0, &y0));
        assert_eq!(*st.f1(), f(st.t1(), &st.y1));
        let d = 1e-7 * st.h;
        let slope = |t: f64| (st.eval(t + d) - st.eval(t - d)) / (2.0 * d);
        // Central differences over 1e-7 of the step: measured 5.8e-9, 3.2e-9.
        within(
            "dense slope at t0 against f0",
            apart(&slope(st.t0 + d), st.f0()),
            6e-8,
        );
        within(
            "dense slope at t1 against f1",
            apart(&slope(st.t1() - d), st.f1()),
            4e-8,
        );
        // A second call changes nothing and costs nothing.
        let (n, before) = (s.evaluations, st.eval(st.t0 + 0.5 * st.h));
        s.make_dense(&mut f, &st);
        assert_eq!(s.evaluations, n);
        assert_eq!(st.eval(st.t0 + 0.5 * st.h), before);
    }
}
