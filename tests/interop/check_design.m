% Control design checked against GNU Octave + control: lqr, dlqr, kalman, hsvd and btamodred on
% models exported by piezolink. check_design('prepare', DIR) reads DIR/model.mat (undamped) and
% DIR/damped.mat and writes the problems to DIR/problems.mat; design_dump solves them with the
% library into DIR/results.mat; check_design('compare', DIR) checks the results to 1e-8.
% Prints one line per check; exits 1 on the first failure.
%
% The Riccati references are Octave's lqr, dlqr and kalman on the realization balanced by
% Octave's balance (x = T xb, T a scaled permutation), mapped back, and that solution refined by
% two Newton steps (Lyapunov equations by Octave's lyap/dlyap): on the flexible link the states
% differ in scale by up to 1e4 and the Schur method on the raw matrices leaves a Riccati residual
% of about 1e-9 of its terms (K off by 1e-7); Octave on the raw matrices is printed beside.
function check_design(action, dir)
  pkg load control
  switch action
    case 'prepare'
      prepare(dir);
    case 'compare'
      compare(dir);
    otherwise
      fail('unknown action %s', action);
  end
end

function prepare(dir)
  d = load(fullfile(dir, 'model.mat'));
  g = load(fullfile(dir, 'damped.mat'));
  A = d.A; B = d.B; C = d.C;
  Ts = 1e-3;
  sysd = c2d(ss(A, B, C, d.D), Ts, 'zoh');
  [Ad, Bd] = ssdata(sysd);
  Qw = C' * diag([1 1e4 10]) * C;
  R5 = diag([1 1e-6 1e-6 1e-6 1e-6]);
  N5 = 0.5 * C(1, :)' * [1 0 0 0 0];
  S = struct();
  k = 0;
  % 1: the issue's example: theta = 1, tip = 1e4, torque = 1
  k = k + 1; S = lqr_case(S, k, A, B(:, 1), C' * diag([1 1e4 0]) * C, 1, [], 0);
  % 2: torque and the four patch voltages, strain weighted, a cross term
  k = k + 1; S = lqr_case(S, k, A, B(:, 1:5), Qw, R5, N5, 0);
  % 3: discrete (zero-order hold at 1 ms), the same weights and cross term
  k = k + 1; S = lqr_case(S, k, Ad, Bd(:, 1:5), Qw, R5, N5, Ts);
  % 4: no weight on theta: refused as not detectable
  k = k + 1; S = lqr_case(S, k, A, B(:, 1), C' * diag([0 1e4 1]) * C, 1, [], 0);
  % 5, 6: Kalman filter, noise on the torque and the tip force, every output measured
  Qn = diag([1e-2 1e-4]); Rn = diag([1e-6 1e-8 1e-6]);
  k = k + 1; S = kalman_case(S, k, A, B(:, [1 6]), C, Qn, Rn, [], 0);
  k = k + 1; S = kalman_case(S, k, Ad, Bd(:, [1 6]), C, Qn, Rn, 0.1 * sqrt(Qn) * [1 0 0; 0 0 0] * sqrt(Rn), Ts);
  % 7, 8: balanced truncation of the damped model to order 6 (the rigid pair + 4), alpha given
  % and the library's default; 9: discrete
  k = k + 1; S = balred_case(S, k, g.A, g.B, g.C, g.D, -1e-6, 6, 0);
  k = k + 1; S = balred_case(S, k, g.A, g.B, g.C, g.D, 0, 6, 0);
  gd = c2d(ss(g.A, g.B, g.C, g.D), Ts, 'zoh');
  [a, b, c, dd] = ssdata(gd);
  k = k + 1; S = balred_case(S, k, a, b, c, dd, 1 - 1e-6, 6, Ts);
  % 10: the reduced FEM (8 elements, stiffness damping 1e-5 s), theta and tip weighted: ||A|| =
  % 5e9 with poles up to 2e4 rad/s, an ill-conditioned equation: Octave's lqr fails on the raw
  % matrices and leaves a residual of 1e-5 balanced; checked to 1e-6 (gain) and 1e-5 (solution),
  % with the residual no larger than Octave's
  f = load(fullfile(dir, 'fem.mat'));
  k = k + 1; S = lqr_case(S, k, f.A, f.B(:, 1), f.C' * diag([1 1e4 zeros(1, rows(f.C) - 2)]) * f.C, 1, [], 0);
  S.(sprintf('c%d_tol', k)) = [1e-6 1e-5];
  S.ncase = k;
  save('-v6', fullfile(dir, 'problems.mat'), '-struct', 'S');
  printf('octave: wrote %d design problems\n', k);
end

function S = lqr_case(S, k, A, B, Q, R, N, Ts)
  p = sprintf('c%d_', k);
  S.([p 'kind']) = 1; S.([p 'A']) = A; S.([p 'B']) = B; S.([p 'Q']) = Q; S.([p 'R']) = R;
  S.([p 'N']) = N; S.([p 'Ts']) = Ts;
end
function S = kalman_case(S, k, A, G, C, Qn, Rn, Nn, Ts)
  p = sprintf('c%d_', k);
  S.([p 'kind']) = 2; S.([p 'A']) = A; S.([p 'G']) = G; S.([p 'C']) = C; S.([p 'Qn']) = Qn;
  S.([p 'Rn']) = Rn; S.([p 'Nn']) = Nn; S.([p 'Ts']) = Ts;
end
function S = balred_case(S, k, A, B, C, D, alpha, order, Ts)
  p = sprintf('c%d_', k);
  S.([p 'kind']) = 3; S.([p 'A']) = A; S.([p 'B']) = B; S.([p 'C']) = C; S.([p 'D']) = D;
  S.([p 'alpha']) = alpha; S.([p 'order']) = order; S.([p 'Ts']) = Ts;
end

function compare(dir)
  P = load(fullfile(dir, 'problems.mat'));
  Rs = load(fullfile(dir, 'results.mat'));
  for k = 1:P.ncase
    p = sprintf('c%d_', k);
    g = @(name) P.([p name]);
    r = @(name) Rs.([p name]);
    Ts = g('Ts');
    switch g('kind')
      case 1
        compare_lqr(k, g, r, Ts);
      case 2
        compare_kalman(k, g, r, Ts);
      case 3
        compare_balred(k, g, r, Ts);
    end
  end
  printf('octave: design checks passed\n');
end

function compare_lqr(k, g, r, Ts)
  A = g('A'); B = g('B'); Q = g('Q'); R = g('R'); N = g('N');
  if isempty(N) N = zeros(size(B)); end
  what = ifelse(Ts > 0, 'dlqr', 'lqr');
  if k == 4
    % the refusal: Octave finds the same pair not detectable
    [V, E] = eig((Q + Q') / 2); Cq = (V * sqrt(max(E, 0)))';
    check(r('status') == 1 && ! isempty(strfind(r('message'), 'not detectable')) && ...
          ! isdetectable(A, Cq), 'case %d: no theta weight refused (%s); Octave isdetectable: %d', ...
          k, r('message'), isdetectable(A, Cq));
    return;
  end
  check(r('status') == 0, 'case %d: %s solved (%s)', k, what, r('message'));
  [T, Ab] = balance(A);
  if Ts > 0 solve = @dlqr; else solve = @lqr; end
  [Kb, Xb] = solve(Ab, T \ B, T' * Q * T, R, T' * N);
  try
    [K0, X0] = solve(A, B, Q, R, N);
  catch failure  % the raw matrices may be too badly scaled for Octave
    printf('octave: info: case %d: Octave %s on the raw matrices failed: %s\n', k, what, failure.message);
    K0 = NaN(size(Kb)); X0 = NaN(size(Xb));
  end
  Ko = Kb / T; Xo = T' \ Xb / T;
  [Kr, Xr] = refine(A, B, Q, R, N, Ts, Xo);
  K = r('K'); X = r('X');
  pl = sort_poles(r('pr') + 1i * r('pi'));
  po = sort_poles(eig(A - B * Ko));
  report(k, sprintf('%s, %d inputs', what, columns(B)), K, X, Ko, Xo, K0, X0, Kr, Xr, pl, po, residual(A, B, Q, R, N, Ts, X), ...
         min(residual(A, B, Q, R, N, Ts, X0), residual(A, B, Q, R, N, Ts, Xo)), ...
         residual(A, B, Q, R, N, Ts, Xr), tolerance(g));
end

function compare_kalman(k, g, r, Ts)
  A = g('A'); G = g('G'); C = g('C'); Qn = g('Qn'); Rn = g('Rn'); Nn = g('Nn');
  if isempty(Nn) Nn = zeros(columns(G), rows(C)); end
  check(r('status') == 0, 'case %d: kalman solved (%s)', k, r('message'));
  [T, Ab] = balance(A);
  mk = @(a, gg, c) ss(a, gg, c, zeros(rows(c), columns(gg)), ifelse(Ts > 0, Ts, 0));
  [~, Lb, Pb] = kalman(mk(Ab, T \ G, C * T), Qn, Rn, Nn);
  [~, L0, P0] = kalman(mk(A, G, C), Qn, Rn, Nn);
  Lo = T * Lb; Po = T * Pb * T';
  % the dual regulator of the filter: (A', C', G Qn G', Rn, G Nn), K = L'
  [Kr, Pr] = refine(A', C', G * Qn * G', Rn, G * Nn, Ts, Po);
  pl = sort_poles(r('pr') + 1i * r('pi'));
  po = sort_poles(eig(A - Lo * C));
  report(k, sprintf('kalman (%s), %d measurements', ifelse(Ts > 0, 'discrete', 'continuous'), rows(C)), ...
         r('L')', r('P'), Lo', Po, ...
         L0', P0, Kr, Pr, pl, po, residual(A', C', G * Qn * G', Rn, G * Nn, Ts, r('P')), ...
         min(residual(A', C', G * Qn * G', Rn, G * Nn, Ts, P0), residual(A', C', G * Qn * G', Rn, G * Nn, Ts, Po)), ...
         residual(A', C', G * Qn * G', Rn, G * Nn, Ts, Pr), tolerance(g));
end

% Gain and solution of the library (K, X) against Octave on the balanced realization (Ko, Xo):
% 1e-8 relative (tol: [gain and poles, solution]), and a Riccati residual no larger than the smaller of Octave's (raw K0, X0
% and balanced).
% Printed beside: both against the Newton-refined solution (Kr, Xr), a better reference where its
% residual is smaller (continuous time; in discrete time at 1 ms the Stein equation of the
% refinement is worse conditioned than the Riccati equation).
function report(k, what, K, X, Ko, Xo, K0, X0, Kr, Xr, pl, po, res, res0, resr, tol)
  rel = @(a, b) norm(a - b, 'fro') / norm(b, 'fro');
  eK = rel(K, Ko); eX = rel(X, Xo); eP = max(abs(pl - po)) / max(abs(po));
  check(eK <= tol(1) && eX <= tol(end) && eP <= tol(1) && res <= max(1e-11, res0), ...
        'case %d: %s, %d states against Octave: gain %.2g, Riccati solution %.2g, closed-loop poles %.2g (to %.0e); residual %.2g (Octave %.2g)', ...
        k, what, columns(K), eK, eX, eP, tol(1), res, res0);
  if resr < res0
    printf('octave: info: case %d: from the refined solution (residual %.2g): library gain %.2g, solution %.2g; Octave balanced %.2g, %.2g; Octave raw %.2g, %.2g\n', ...
           k, resr, rel(K, Kr), rel(X, Xr), rel(Ko, Kr), rel(Xo, Xr), rel(K0, Kr), rel(X0, Xr));
  else
    printf('octave: info: case %d: the Newton refinement does not lower the residual (%.2g)\n', k, resr);
  end
end

% Two Newton (Kleinman) steps from X with Octave's lyap/dlyap: the closed loop of the gain of X,
% then the cost of that gain, x'(Q - N K - K'N' + K'RK)x, as a Lyapunov equation.
function [K, X] = refine(A, B, Q, R, N, Ts, X)
  for it = 1:2
    if Ts > 0
      K = (R + B' * X * B) \ (B' * X * A + N');
    else
      K = R \ (B' * X + N');
    end
    Acl = A - B * K; W = Q - N * K - K' * N' + K' * R * K; W = (W + W') / 2;
    if Ts > 0 X = dlyap(Acl', W); else X = lyap(Acl', W); end
    X = (X + X') / 2;
  end
  if Ts > 0 K = (R + B' * X * B) \ (B' * X * A + N'); else K = R \ (B' * X + N'); end
end

function compare_balred(k, g, r, Ts)
  A = g('A'); B = g('B'); C = g('C'); D = g('D'); alpha = g('alpha'); order = g('order');
  check(r('status') == 0, 'case %d: balred solved (%s)', k, r('message'));
  sys = ss(A, B, C, D, ifelse(Ts > 0, Ts, 0));
  if alpha == 0
    hsv = hsvd(sys);                    % Octave's default offset, 1e-8
    al = ifelse(Ts > 0, 1 - 1e-8, -1e-8);
  else
    hsv = hsvd(sys, 'alpha', alpha);
    al = alpha;
  end
  h = r('hsv');
  ns = r('ns'); nr = r('nr');
  ok = numel(h) == numel(hsv) && ns == numel(hsv) && nr == order;
  eh = max(abs(h - hsv) ./ hsv);
  % the reduced model against Octave's btamodred (square-root B&T, AB09ID) of the same order
  sysr = btamodred(sys, order, 'alpha', al);
  red = ss(r('Ar'), r('Br'), r('Cr'), r('Dr'), ifelse(Ts > 0, Ts, 0));
  wmax = ifelse(Ts > 0, pi / Ts, 1e4);
  w = logspace(-1, log10(wmax) - 1e-9, 400);
  G1 = freqresp(red, w); G2 = freqresp(sysr, w); G0 = freqresp(sys, w);
  er = 0; gmax = 0; gerr = 0;
  for i = 1:numel(w)
    er = max(er, norm(G1(:, :, i) - G2(:, :, i)));
    gmax = max(gmax, norm(G0(:, :, i)));
    gerr = max(gerr, norm(G0(:, :, i) - G1(:, :, i)));
  end
  bound = 2 * sum(hsv(order - (rows(A) - ns) + 1:end));
  check(ok && eh <= 1e-8 && er <= 1e-8 * gmax && abs(r('bound') - bound) <= 1e-8 * bound && gerr <= r('bound'), ...
        'case %d: hsvd (%s, %d stable states): largest relative difference %.2g; order %d against btamodred: %.2g of max|G|; bound %.4g, grid error %.4g', ...
        k, ifelse(Ts > 0, 'discrete', 'continuous'), ns, eh, nr, er / gmax, r('bound'), gerr);
end

function t = tolerance(g)
  try t = g('tol'); catch t = 1e-8; end
end

function p = sort_poles(p)
  [~, i] = sortrows([abs(p(:)), imag(p(:))]);
  p = p(i);
end

% Riccati residual relative to the sum of the norms of its terms
function e = residual(A, B, Q, R, N, Ts, X)
  if Ts > 0
    F = A' * X * B + N; H = R + B' * X * B; T1 = A' * X * A;
    Res = T1 - X - F * (H \ F') + Q;
    sc = norm(T1, 'fro') + norm(X, 'fro') + norm(F * (H \ F'), 'fro') + norm(Q, 'fro');
  else
    F = X * B + N;
    Res = A' * X + X * A - F * (R \ F') + Q;
    sc = 2 * norm(A' * X, 'fro') + norm(F * (R \ F'), 'fro') + norm(Q, 'fro');
  end
  e = norm(Res, 'fro') / sc;
end

function check(ok, fmt, varargin)
  msg = sprintf(fmt, varargin{:});
  if ok
    printf('octave: ok: %s\n', msg);
  else
    fail(msg);
  end
end
function fail(fmt, varargin)
  printf('octave: FAILED: %s\n', sprintf(fmt, varargin{:}));
  exit(1);
end
