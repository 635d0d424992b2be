set terminal pngcairo size 800,500 font 'Sans,11'
set output 'sensitivity_tornado.png'
set termoption noenhanced
set grid x
set style fill solid 0.7
unset key
set title 'Local elasticities d ln J / d ln k at the analysed gains (by magnitude)'
set xlabel 'elasticity'
set ytics nomirror
set yrange [-0.7:5.7]
plot 'sensitivity_elasticity.dat' using (0.5*$3):1:(0.5*abs($3)):(0.35):ytic(2) with boxxyerror lc rgb '#1f77b4'
