set terminal pngcairo size 800,500 font 'Sans,11'
set output 'sensitivity_robustness.png'
set termoption noenhanced
set grid
set style fill solid 0.6
unset key
stats 'sensitivity_robustness.dat' using 1 nooutput
bw = (STATS_max - STATS_min) / 30.0 + 1e-12
bin(x) = bw * floor(x / bw) + bw / 2
set boxwidth bw
set xlabel 'cost J'
set ylabel 'samples'
set title sprintf('Cost over %d robot-parameter samples (nominal %.4g)', STATS_records, 39.5160174923179)
plot 'sensitivity_robustness.dat' using (bin($1)):(1.0) smooth frequency with boxes
