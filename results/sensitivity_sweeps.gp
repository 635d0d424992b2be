set terminal pngcairo size 900,550 font 'Sans,11'
set output 'sensitivity_sweeps.png'
set termoption noenhanced
set grid
set logscale xy
set key outside right
set xlabel 'gain / analysed value'
set ylabel 'cost J'
set title 'One-at-a-time sweeps (the others fixed)'
names = 'K1 K2 K3 K4 KP_tau KI_tau'
plot for [i=0:5] 'sensitivity_sweeps.dat' index i using 1:2 with linespoints pt 7 ps 0.5 lw 2 title word(names, i+1)
