% Peer baseline: Octave control's bode on the state space that piezolink exported.
%
%   octave-cli --norc --no-history --quiet freq_octave.m MODEL.mat FREQS.txt OUT.csv BUDGET_S
%
% sys = ss(A, B(:, tau), C(tip, :), 0) with the exported A, B, C (built from Mq, Dq, Kq, Bq
% as x = [q; q'] when the export left the dense A out, the reduced FEM's Kq from KM, KC, KE).
% [mag, pha] = bode(sys, w) (w in rad/s) is timed in one call on the whole list when a probe
% of 5 frequencies says it fits in BUDGET_S; otherwise on chunks of 5 frequencies, spread over
% the list, until the budget is spent, and the time per frequency extrapolates to the list.
% Prints one JSON line; OUT.csv gets f_Hz,re,im of the frequencies computed.
pkg load control
warning("off", "all");  % singular-to-machine-precision warnings at resonances; judged by the comparison
args = argv();
matfile = args{1}; ffile = args{2}; outfile = args{3}; budget = str2double(args{4});
d = load(matfile);
f = load(ffile); f = f(:);
nf = numel(f);
ju = find(strcmp(cellstr(d.input_names), 'tau'));
ky = find(strcmp(cellstr(d.output_names), 'tip'));
t0 = tic;
if isfield(d, 'A')
  A = d.A; B = d.B(:, ju); C = d.C(ky, :);
else
  n = size(d.Mq, 1);
  if isfield(d, 'KM')
    K = full(d.KM) - full(d.KC' * (d.KE \ d.KC));
  else
    K = full(d.Kq);
  end
  if isfield(d, 'Dq'), D = full(d.Dq); else, D = zeros(n); end
  X = full(d.Mq) \ [K, D, d.Bq(:, ju)];
  A = [zeros(n), eye(n); -X(:, 1:n), -X(:, n+1:2*n)];
  B = [zeros(n, 1); X(:, 2*n+1)];
  C = [d.Cq(ky, :), zeros(1, n)];
end
sys = ss(A, B, C, 0);
t_build = toc(t0);
% spread order: every 2^k-th frequency first
order = [];
step = 2^ceil(log2(max(nf, 1)));
seen = false(nf, 1);
while step >= 1
  idx = 1:step:nf;
  idx = idx(~seen(idx));
  seen(idx) = true;
  order = [order, idx];
  step = floor(step / 2);
end
H = nan(nf, 1);
% probe: the first few frequencies; if the whole list fits in the budget, one bode call on all
% of it is the measurement (set-up included once); otherwise chunks until the budget is spent.
chunk = 5;
sel = order(1:min(chunk, nf));
t1 = tic;
[mag, pha] = bode(sys, 2 * pi * f(sel));
t_probe = toc(t1);
if t_probe / numel(sel) * nf < budget
  t1 = tic;
  [mag, pha] = bode(sys, 2 * pi * f);
  t_loop = toc(t1);
  H = mag(:) .* exp(1i * pha(:) * pi / 180);
  done = nf;
else
  H(sel) = mag(:) .* exp(1i * pha(:) * pi / 180);
  done = numel(sel); t_loop = t_probe;
  while done < nf && toc(t0) < budget
    sel = order(done + 1:min(done + chunk, nf));
    t1 = tic;
    [mag, pha] = bode(sys, 2 * pi * f(sel));
    t_loop = t_loop + toc(t1);
    H(sel) = mag(:) .* exp(1i * pha(:) * pi / 180);
    done = done + numel(sel);
  end
end
per = t_loop / done;
fo = fopen(outfile, 'w');
fprintf(fo, 'f_Hz,re,im\n');
for i = 1:nf
  if ~isnan(H(i)), fprintf(fo, '%.17g,%.17g,%.17g\n', f(i), real(H(i)), imag(H(i))); end
end
fclose(fo);
printf(['{"kind":"freq","peer":"octave-bode","states":%d,"points":%d,"computed":%d,' ...
        '"build_s":%.9g,"wall_s":%.9g,"per_freq_s":%.9g,"est_total_s":%.9g,"finished":%d,"ok":1}\n'], ...
       size(A, 1), nf, done, t_build, t_loop, per, per * nf, done == nf);
