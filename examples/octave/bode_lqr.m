% Load a model exported by `piezolink export --format mat`, plot the Bode diagram of
% torque -> tip deflection to bode.png (no display), design an LQR on the hub torque and
% simulate the closed loop from an initial hub angle.
%   piezolink export --model amm --modes 5 --format mat -o model.mat
%   PIEZOLINK_MODEL=model.mat octave-cli --norc --no-history --quiet bode_lqr.m
pkg load control
file = getenv('PIEZOLINK_MODEL');
if isempty(file), file = 'model.mat'; end
d = load(file);
sys = ss(d.A, d.B, d.C, d.D);
n = size(d.Mq, 1);
itau = find(strcmp(d.input_names, 'tau'));
itip = find(strcmp(d.output_names, 'tip'));
ith = find(strcmp(d.output_names, 'theta'));

% Bode diagram, torque -> tip, 0.1 Hz .. 1 kHz
f = logspace(-1, 3, 400);
H = squeeze(freqresp(sys(itip, itau), 2 * pi * f));
warning('off', 'Octave:gnuplot-graphics');
try
  graphics_toolkit('gnuplot');   % renders without a display
catch
end
h = figure('visible', 'off');
subplot(2, 1, 1); semilogx(f, 20 * log10(abs(H))); grid on;
ylabel('|G| (dB, m/(N m))'); title(sprintf('%s: torque -> tip deflection', d.model));
subplot(2, 1, 2); semilogx(f, unwrap(angle(H)) * 180 / pi); grid on;
xlabel('f (Hz)'); ylabel('phase (deg)');
print(h, '-dpng', 'bode.png');
printf('example: wrote bode.png (%s, %d coordinates)\n', d.model, n);

% LQR on the torque: regulate theta and the tip deflection, penalize the rates lightly
Q = zeros(2 * n); Q(1, 1) = 100;                  % theta
Q = Q + 1e4 * d.C(itip, :)' * d.C(itip, :);        % tip deflection
Q(n + 1:end, n + 1:end) = Q(n + 1:end, n + 1:end) + 1e-2 * eye(n);
R = 1;
K = lqr(sys.a, sys.b(:, itau), Q, R);
cl = ss(d.A - d.B(:, itau) * K, zeros(2 * n, 1), d.C, zeros(size(d.C, 1), 1));
x0 = zeros(2 * n, 1); x0(1) = 0.1;                 % 0.1 rad initial hub angle
t = (0:0.001:3)';
[y, t] = initial(cl, x0, t);
printf('example: LQR closed loop, theta %.3g rad -> %.3g rad after %.1f s, peak |tip| %.3g m\n', ...
       y(1, ith), y(end, ith), t(end), max(abs(y(:, itip))));
if ~(abs(y(end, ith)) < 1e-2 * abs(y(1, ith))), error('the LQR loop did not settle'); end
